# GTSAM 4.3 side of vimu's factor-graph backend, run inside the interpreter that vimu embeds.
# Rust hands over plain lists; everything GTSAM-specific stays in this file, so that a C++
# backend can replace it behind the same Rust trait.
import numpy as np
import gtsam
from gtsam.symbol_shorthand import B, O, V, X


def _params(gravity, coriolis, noise):
    p = gtsam.PreintegrationCombinedParams(np.array(gravity, dtype=float))
    gyro_sigma, accel_sigma, gyro_rw, accel_rw, integ_sigma = noise
    p.setGyroscopeCovariance(gyro_sigma ** 2 * np.eye(3))
    p.setAccelerometerCovariance(accel_sigma ** 2 * np.eye(3))
    p.setBiasOmegaCovariance(gyro_rw ** 2 * np.eye(3))
    p.setBiasAccCovariance(accel_rw ** 2 * np.eye(3))
    p.setIntegrationCovariance(integ_sigma ** 2 * np.eye(3))
    if any(c != 0.0 for c in coriolis):
        p.setOmegaCoriolis(np.array(coriolis, dtype=float))
    return p


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _point_velocity(values, keys, rate, point):
    """R, the body-frame velocity R^T v and the point's velocity R^T v + w x l."""
    r = values.atPose3(keys[0]).rotation().matrix()
    vb = r.T @ values.atVector(keys[1])
    return r, vb, vb + np.cross(rate, point)


def _nhc_factor(k, rate, point, sigmas):
    """Lateral and vertical body velocity of the point are zero. GTSAM moves R as R Exp(xi),
    so d(R^T v)/d(xi_r) = [R^T v x]; the translation does not enter."""
    def error(this, values, jac):
        r, vb, vp = _point_velocity(values, this.keys(), rate, point)
        if jac is not None:
            hx = np.zeros((2, 6))
            hx[:, :3] = _skew(vb)[1:3]
            jac[0] = hx
            jac[1] = r.T[1:3]
        return vp[1:3]
    return gtsam.CustomFactor(gtsam.noiseModel.Diagonal.Sigmas(np.array(sigmas)), [X(k), V(k)], error)


def _odometer_factor(k, speed, rate, point, sigma):
    """(1 + scale) times the point's forward body velocity is the odometer's speed."""
    def error(this, values, jac):
        r, vb, vp = _point_velocity(values, this.keys(), rate, point)
        s = 1.0 + values.atVector(this.keys()[2])[0]
        if jac is not None:
            hx = np.zeros((1, 6))
            hx[0, :3] = s * _skew(vb)[0]
            jac[0] = hx
            jac[1] = s * r.T[0:1]
            jac[2] = np.array([[vp[0]]])
        return np.array([s * vp[0] - speed])
    return gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(1, sigma), [X(k), V(k), O(0)], error)


def qr_marginals(graph, result):
    """The joint-marginal query of the whole graph linearized at the result, through a Bayes
    tree factored by QR (an ISAM2 given the graph and the result once: its first update
    linearizes there and does not relinearize)."""
    p = gtsam.ISAM2Params()
    p.setFactorization("QR")
    isam = gtsam.ISAM2(p)
    isam.update(graph, result)
    return isam.jointMarginalCovariance


def joint_marginals(graph, result, isam=None):
    """The joint-marginal query of a solved problem: ISAM2's own Bayes tree (linearized where
    ISAM2 last relinearized), or for batch one Marginals (a Cholesky factorization of the
    whole graph linearized at the result). Where Cholesky meets a system too poorly
    conditioned for it (a long unaided tail of a low-cost IMU: metres of position uncertainty
    beside millimetre-tight preintegration), the same marginals by QR."""
    if isam is not None:
        return isam.jointMarginalCovariance
    try:
        return gtsam.Marginals(graph, result).jointMarginalCovariance
    except RuntimeError as e:
        if "Indeterminate" not in str(e):
            raise
        return qr_marginals(graph, result)


def epoch_covariances(joint, n):
    """Flat row-major 9x9 joint marginal covariance of (X(k), V(k)) for each k < n, in GTSAM's
    tangent coordinates: Pose3 rotation then translation (both in the body frame), then
    velocity (navigation frame). The blocks are taken by key because a JointMarginal's full
    matrix need not follow the query order."""
    out = []
    for k in range(n):
        j = joint([X(k), V(k)])
        c = np.empty((9, 9))
        c[:6, :6] = j.at(X(k), X(k))
        c[:6, 6:] = j.at(X(k), V(k))
        c[6:, :6] = j.at(V(k), X(k))
        c[6:, 6:] = j.at(V(k), V(k))
        out.extend(c.ravel().tolist())
    return out


def solve(mode, gravity, coriolis, noise, lever_arm, init, init_sigma, epoch_t, imu_start, imu, gnss, guess=None,
          nhc=None, zupt=None, odometer=None, scale_sigma=0.0, zaru=None):
    """init: [px,py,pz, vx,vy,vz, qw,qx,qy,qz, bgx,bgy,bgz, bax,bay,baz];
    init_sigma: [pos, vel, att, gyro bias, accel bias] (one sigma each, SI);
    imu: flat [dt, ax, ay, az, gx, gy, gz] * N; imu_start[k]: first IMU row between epoch
    k-1 and k (len = epochs + 1); gnss: flat [valid, px, py, pz, sx, sy, sz] per epoch.
    guess: optional flat initial values in the layout of init, one per epoch (otherwise the
    states are dead-reckoned from the prior, which diverges for long low-cost runs).
    Vehicle constraints per epoch: nhc [valid, w(3), l(3), sigma_lat, sigma_vert], zupt
    [valid, sigma], odometer [valid, speed, w(3), l(3), sigma] (w the body rate, l the point
    from the IMU), with a zero-mean prior of scale_sigma on the one odometer scale factor O(0)
    (used when > 0); zaru [valid, gyro bias(3), sigma] a prior on the gyro part of the bias
    at a static epoch.
    Returns flat [px,py,pz, vx,vy,vz, qw,qx,qy,qz, bg(3), ba(3)] per epoch, the epochs'
    covariances (epoch_covariances), the final error and the odometer scale factor (or
    None)."""
    params = _params(gravity, coriolis, noise)
    imu = np.asarray(imu, dtype=float).reshape(-1, 7)
    gnss = np.asarray(gnss, dtype=float).reshape(-1, 7)
    lever = np.array(lever_arm, dtype=float)
    n = len(epoch_t)
    nhc = np.zeros((n, 9)) if nhc is None else np.asarray(nhc, dtype=float).reshape(-1, 9)
    zupt = np.zeros((n, 2)) if zupt is None else np.asarray(zupt, dtype=float).reshape(-1, 2)
    zaru = np.zeros((n, 5)) if zaru is None else np.asarray(zaru, dtype=float).reshape(-1, 5)
    odometer = np.zeros((n, 9)) if odometer is None else np.asarray(odometer, dtype=float).reshape(-1, 9)

    graph = gtsam.NonlinearFactorGraph()  # factors not yet handed to ISAM2
    every = gtsam.NonlinearFactorGraph()  # all factors, for the final error
    values = gtsam.Values()

    def add(f):
        graph.add(f)
        every.add(f)

    def unpack(x):
        q = x[6:10]
        rot = gtsam.Rot3.Quaternion(q[0], q[1], q[2], q[3])
        return (gtsam.Pose3(rot, np.array(x[0:3])), np.array(x[3:6]),
                gtsam.imuBias.ConstantBias(np.array(x[13:16]), np.array(x[10:13])))

    pose, vel, bias = unpack(init)
    guess = None if guess is None else np.asarray(guess, dtype=float).reshape(-1, 16)
    sp, sv, sa, sbg, sba = init_sigma
    add(gtsam.PriorFactorPose3(X(0), pose, gtsam.noiseModel.Diagonal.Sigmas(np.array([sa] * 3 + [sp] * 3))))
    add(gtsam.PriorFactorVector(V(0), vel, gtsam.noiseModel.Isotropic.Sigma(3, sv)))
    add(gtsam.PriorFactorConstantBias(B(0), bias, gtsam.noiseModel.Diagonal.Sigmas(np.array([sba] * 3 + [sbg] * 3))))

    if scale_sigma > 0.0:
        add(gtsam.PriorFactorVector(O(0), np.zeros(1), gtsam.noiseModel.Isotropic.Sigma(1, scale_sigma)))
        values.insert(O(0), np.zeros(1))

    isam = None
    if mode == "incremental":
        ip = gtsam.ISAM2Params()
        # QR, as for batch below: Cholesky squares the condition number.
        ip.setFactorization("QR")
        isam = gtsam.ISAM2(ip)
    new_values = gtsam.Values()
    state = gtsam.NavState(pose, vel)
    for k in range(n):
        if k > 0:
            pim = gtsam.PreintegratedCombinedMeasurements(params, bias)
            for row in imu[imu_start[k]:imu_start[k + 1]]:
                pim.integrateMeasurement(row[1:4], row[4:7], row[0])
            add(gtsam.CombinedImuFactor(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), B(k), pim))
            state = pim.predict(state, bias)
        g = gnss[k]
        if g[0] > 0.5:
            model = gtsam.noiseModel.Diagonal.Sigmas(g[4:7])
            if np.any(lever != 0.0):
                add(gtsam.GPSFactorArm(X(k), g[1:4], lever, model))
            else:
                add(gtsam.GPSFactor(X(k), g[1:4], model))
        c = nhc[k]
        if c[0] > 0.5:
            add(_nhc_factor(k, c[1:4].copy(), c[4:7].copy(), c[7:9].copy()))
        if zupt[k][0] > 0.5:
            add(gtsam.PriorFactorVector(V(k), np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, zupt[k][1])))
        if zaru[k][0] > 0.5:
            # ConstantBias's tangent is [accelerometer, gyro]: the accelerometer part stays free.
            sig = np.array([10.0] * 3 + [zaru[k][4]] * 3)
            add(gtsam.PriorFactorConstantBias(B(k), gtsam.imuBias.ConstantBias(np.zeros(3), zaru[k][1:4].copy()),
                                              gtsam.noiseModel.Diagonal.Sigmas(sig)))
        c = odometer[k]
        if c[0] > 0.5:
            add(_odometer_factor(k, c[1], c[2:5].copy(), c[5:8].copy(), c[8]))
        target = new_values if isam is not None else values
        if isam is not None and k == 0 and scale_sigma > 0.0:
            new_values.insert(O(0), values.atVector(O(0)))
        if guess is not None:
            gp, gv, gb = unpack(guess[k])
            target.insert(X(k), gp)
            target.insert(V(k), gv)
            target.insert(B(k), gb)
        else:
            target.insert(X(k), state.pose())
            target.insert(V(k), state.velocity())
            target.insert(B(k), bias)
        if isam is not None:
            isam.update(graph, new_values)
            graph.resize(0)
            new_values = gtsam.Values()
            est = isam.calculateEstimate()
            state = gtsam.NavState(est.atPose3(X(k)), est.atVector(V(k)))
            bias = est.atConstantBias(B(k))

    if isam is not None:
        result = isam.calculateEstimate()
    else:
        lm = gtsam.LevenbergMarquardtParams()
        lm.setMaxIterations(100)
        # QR, not Cholesky, which squares the condition number: with a bias walk 1e5 times
        # tighter than the bias prior (a constant turn-on bias, its walk floored) Cholesky's
        # steps stopped short of the optimum (tests/consistency.rs, constant gyro bias). It
        # costs about 7 % of a 600 s run.
        lm.setLinearSolverType("MULTIFRONTAL_QR")
        result = gtsam.LevenbergMarquardtOptimizer(every, values, lm).optimize()
    error = every.error(result)
    cov = epoch_covariances(joint_marginals(every, result, isam), n)

    scale = float(result.atVector(O(0))[0]) if scale_sigma > 0.0 else None
    out = []
    for k in range(n):
        p = result.atPose3(X(k))
        qq = p.rotation().toQuaternion()
        b = result.atConstantBias(B(k))
        out.extend(list(p.translation()) + list(result.atVector(V(k))))
        out.extend([qq.w(), qq.x(), qq.y(), qq.z()])
        out.extend(list(b.gyroscope()) + list(b.accelerometer()))
    return out, cov, error, scale
