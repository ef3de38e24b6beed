//! Value-iteration benchmark (placeholder until the MDP solvers land).
fn main() {}
