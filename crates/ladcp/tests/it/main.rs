//! Integration tests of the `ladcp` driver and binary.

mod cli;
mod hostile;
#[path = "../products/mod.rs"]
mod products;
mod reliability;
