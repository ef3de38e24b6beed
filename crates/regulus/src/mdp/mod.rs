//! Finite Markov decision processes and their exact and tabular solvers.
