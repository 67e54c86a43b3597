//! Integration tests of the `ladcp` driver and binary.

mod cli;
mod hostile;
mod injection;
#[path = "../products/mod.rs"]
mod products;
mod reliability;
