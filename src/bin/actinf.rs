//! Command-line front end of actinf.
fn main() {}
