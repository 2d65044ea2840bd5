//! The conditional diffusion model of vimu (tch/libtorch).

pub mod conv_probe;
