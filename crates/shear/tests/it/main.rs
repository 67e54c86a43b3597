//! Integration tests of ladcp-shear.

mod faults;
mod fuzz;
#[path = "../inputs/mod.rs"]
mod inputs;
mod plausible;
mod profiles;
mod real;
mod response;
mod sim;
mod synth;
