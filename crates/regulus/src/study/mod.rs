//! The experiments of the seed documents, as library functions that return their data; the
//! CLI writes the tables and plots.

pub mod dp_vs_dqn;

/// Why a study could not run.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Invalid settings.
    #[error("invalid study config: {0}")]
    Config(String),
    /// The MDP failed.
    #[error(transparent)]
    Mdp(#[from] crate::mdp::MdpError),
    /// The env failed.
    #[error(transparent)]
    Env(#[from] crate::env::EnvError),
}
