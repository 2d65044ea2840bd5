fn main() {
    // Only the `gtsam` feature embeds CPython.
    if std::env::var_os("CARGO_FEATURE_GTSAM").is_some() {
        vimu_build::link(&[vimu_build::Native::Python]);
    }
}
