//! Riccati benchmark (placeholder until the solvers land).
fn main() {}
