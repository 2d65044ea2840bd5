pub mod allan;
pub mod demo;
pub mod simulate;
