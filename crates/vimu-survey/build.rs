fn main() {
    // The tests simulate survey flights with vimu-sim, which links MuJoCo; solutions are read
    // through vimu-nav, which embeds CPython for GTSAM.
    vimu_build::link(&[vimu_build::Native::Mujoco, vimu_build::Native::Python]);
}
