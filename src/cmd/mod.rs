pub mod allan;
pub mod convert;
pub mod demo;
pub mod eval;
pub mod generate;
pub mod nav;
pub mod simulate;
pub mod train;
