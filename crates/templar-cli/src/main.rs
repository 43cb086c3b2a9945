//! The `templar` command-line tool.
fn main() {}
