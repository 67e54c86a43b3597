//! Integration tests of the `ladcp` driver and binary.

mod cli;
mod injection;
#[path = "../products/mod.rs"]
mod products;
mod reliability;
