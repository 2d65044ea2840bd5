fn main() {
    // The learned methods train and sample with libtorch (vimu-model).
    vimu_build::link(&[vimu_build::Native::Torch]);
}
