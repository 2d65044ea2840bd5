pub mod allan;
pub mod convert;
pub mod demo;
pub mod nav;
pub mod simulate;
