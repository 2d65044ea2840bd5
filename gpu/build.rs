fn main() {
    vimu_build::link(&[vimu_build::Native::Torch]);
}
