fn main() {
    use vimu_build::Native;
    vimu_build::link(&[Native::Torch, Native::Mujoco, Native::Python]);
}
