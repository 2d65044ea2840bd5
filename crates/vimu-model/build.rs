fn main() {
    // Only the `torch` feature links libtorch.
    if std::env::var_os("CARGO_FEATURE_TORCH").is_some() {
        vimu_build::link(&[vimu_build::Native::Torch]);
    }
}
