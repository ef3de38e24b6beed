//! Optimal control: linearization, Riccati equations, LQR and the hybrid LQR + RL controller.
