//! Integration tests of ladcp-shear.

mod faults;
#[path = "../inputs/mod.rs"]
mod inputs;
mod profiles;
mod real;
mod response;
mod sim;
mod synth;
