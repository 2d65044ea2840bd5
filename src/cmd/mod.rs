pub mod allan;
pub mod demo;
