fn main() {
    // vimu-nav embeds CPython for GTSAM; this crate's tests link it too.
    vimu_build::link(&[vimu_build::Native::Python]);
}
