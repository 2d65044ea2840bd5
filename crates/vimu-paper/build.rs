fn main() {
    // The stages call vimu-sim (MuJoCo), vimu-model (libtorch) and vimu-nav (CPython for
    // GTSAM); this crate's tests link all three.
    vimu_build::link(&[
        vimu_build::Native::Mujoco,
        vimu_build::Native::Torch,
        vimu_build::Native::Python,
    ]);
}
