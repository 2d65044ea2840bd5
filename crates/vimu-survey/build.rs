fn main() {
    // The tests simulate survey flights with vimu-sim, which links MuJoCo.
    vimu_build::link(&[vimu_build::Native::Mujoco]);
}
