//! `ipp`: the command-line edge of the system.
fn main() {}
