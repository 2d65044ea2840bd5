//! Order statistics: the one home of the median and quantile definitions vimu uses. They
//! differ by up to one sample spacing on small sets, so each caller names the one it means
//! and its numbers stay what they were: navigation's CEP95 interpolates (numpy's default,
//! as the peers report it), the survey's thickness takes the nearest rank (95 % of the points
//! at or below it), and the input checks take the element at a rounded index.

/// The element at index n/2 of the sorted values (the upper median for even n); NaN when
/// empty. Reorders `v`.
pub fn median(v: &mut [f64]) -> f64 {
    select(v, v.len() / 2)
}

/// The element at index round((n − 1)·q) of the sorted values; NaN when empty. Reorders `v`.
pub fn quantile_rounded(v: &mut [f64], q: f64) -> f64 {
    let k = (v.len().saturating_sub(1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    select(v, k)
}

/// The `q` quantile of sorted values, linear between order statistics (Hyndman and Fan's
/// type 7, numpy's default); NaN when empty.
pub fn quantile_linear(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let (i, f) = quantile_position(sorted.len(), q);
    quantile_between(sorted[i], sorted.get(i + 1).copied(), f)
}

/// Where [`quantile_linear`]'s `q` quantile of `n` (at least one) sorted values lies: the rank
/// at or below it and the fraction of the way to the next rank (for values that are never
/// all held at once).
pub fn quantile_position(n: usize, q: f64) -> (usize, f64) {
    let x = q.clamp(0.0, 1.0) * n.saturating_sub(1) as f64;
    (x.floor() as usize, x - x.floor())
}

/// The quantile from the value at [`quantile_position`]'s rank, the value at the next rank
/// (none at the last) and the fraction.
pub fn quantile_between(at: f64, next: Option<f64>, f: f64) -> f64 {
    match next {
        Some(n) => at * (1.0 - f) + n * f,
        None => at,
    }
}

/// The smallest value with at least a fraction `q` of the values at or below it (nearest
/// rank, Hyndman and Fan's type 1); NaN when empty. Sorts `v`.
pub fn quantile_nearest_rank(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[k - 1]
}

fn select(v: &mut [f64], k: usize) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let (_, m, _) = v.select_nth_unstable_by(k.min(v.len() - 1), |a, b| a.total_cmp(b));
    *m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three definitions on 1..=10 against their textbook values (numpy's
    /// `percentile(x, 95)` is 9.55; nearest rank ceil(9.5) = 10th value; rounded index
    /// round(8.55) = 9 → 10).
    #[test]
    fn the_definitions_on_one_to_ten() {
        let x: Vec<f64> = (1..=10).map(f64::from).collect();
        assert!((quantile_linear(&x, 0.95) - 9.55).abs() < 1e-12);
        assert_eq!(quantile_linear(&x, 0.5), 5.5);
        assert_eq!(quantile_nearest_rank(&mut x.clone(), 0.95), 10.0);
        assert_eq!(quantile_nearest_rank(&mut x.clone(), 0.5), 5.0);
        assert_eq!(quantile_rounded(&mut x.clone(), 0.95), 10.0);
        assert_eq!(quantile_rounded(&mut x.clone(), 0.5), 6.0);
        let mut odd = [3.0, 1.0, 2.0];
        assert_eq!(median(&mut odd), 2.0);
        assert_eq!(median(&mut x.clone()), 6.0);
        assert_eq!(quantile_rounded(&mut [5.0, 1.0, 4.0, 2.0, 3.0], 1.0), 5.0);
        assert_eq!(quantile_rounded(&mut [5.0, 1.0, 4.0, 2.0, 3.0], 0.0), 1.0);
        assert!(median(&mut []).is_nan() && quantile_linear(&[], 0.5).is_nan());
        assert!(quantile_nearest_rank(&mut [], 0.5).is_nan());
    }
}
