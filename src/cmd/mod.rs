pub mod allan;
pub mod convert;
pub mod demo;
pub mod simulate;
