//! Integration tests of ladcp-io: the CTD and navigation readers through
//! their public API.

mod fuzz;
mod plausible;
