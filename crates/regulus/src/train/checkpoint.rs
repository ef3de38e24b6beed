//! Checkpoints: one file holding everything a run needs to continue bit-exactly.
//!
//! Layout (little-endian): magic `RGCKPT\0\0`, format version (u32), then three sections,
//! each a u64 byte length followed by its bytes: a JSON header (the [`LoopState`] and the
//! agent's name), the agent's own bytes ([`Agent::save`]), the replay buffer's bytes (empty
//! for on-policy agents, which keep none). The file
//! is written atomically ([`crate::files::write_atomic`]), so a crash mid-write leaves the
//! previous checkpoint intact.

use super::{io_err, write_file, LoopState, TrainError};
use crate::agent::Agent;
use crate::replay::{load_replay, ReplayBuffer};
use std::io::Read;
use std::path::Path;

const MAGIC: &[u8; 8] = b"RGCKPT\0\0";
const VERSION: u32 = 1;

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    agent: String,
    state: LoopState,
}

fn section(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    out.extend_from_slice(bytes);
}

/// Saves the agent, its replay buffer (off-policy agents) and the loop state to `path`,
/// atomically.
pub fn save(
    path: &Path,
    agent: &dyn Agent,
    replay: Option<&dyn ReplayBuffer>,
    state: &LoopState,
) -> Result<(), TrainError> {
    let header = serde_json::to_vec(&Header { agent: agent.name().to_string(), state: state.clone() })
        .map_err(|e| TrainError::Checkpoint { path: path.to_path_buf(), message: e.to_string() })?;
    let mut agent_bytes = Vec::new();
    agent.save(&mut agent_bytes).map_err(io_err("serializing the agent"))?;
    let mut replay_bytes = Vec::new();
    if let Some(replay) = replay {
        replay.save(&mut replay_bytes).map_err(io_err("serializing the replay buffer"))?;
    }
    let mut out = Vec::with_capacity(24 + header.len() + agent_bytes.len() + replay_bytes.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    section(&mut out, &header);
    section(&mut out, &agent_bytes);
    section(&mut out, &replay_bytes);
    write_file(path, &out)
}

/// What [`load`] restores besides the agent.
pub struct Restored {
    /// The loop's counters and generator.
    pub state: LoopState,
    /// The replay buffer, when asked for (and the checkpoint holds one).
    pub replay: Option<Box<dyn ReplayBuffer>>,
}

fn read_section<'a>(bytes: &mut &'a [u8], what: &str) -> Result<&'a [u8], String> {
    if bytes.len() < 8 {
        return Err(format!("the file ends before the {what} section (truncated?)"));
    }
    let (len, rest) = bytes.split_at(8);
    let len = u64::from_le_bytes(len.try_into().expect("8 bytes")) as usize;
    if rest.len() < len {
        return Err(format!(
            "the {what} section needs {len} bytes but only {} remain (truncated file)",
            rest.len()
        ));
    }
    let (data, rest) = rest.split_at(len);
    *bytes = rest;
    Ok(data)
}

/// Loads a checkpoint into `agent` (built with the run's config) and returns the rest; with
/// `with_replay`, the replay buffer it must hold.
pub fn load(path: &Path, agent: &mut dyn Agent, with_replay: bool) -> Result<Restored, TrainError> {
    let fail = |message: String| TrainError::Checkpoint { path: path.to_path_buf(), message };
    let mut file = std::fs::File::open(path).map_err(|e| fail(format!("cannot open it: {e}")))?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes).map_err(|e| fail(format!("cannot read it: {e}")))?;
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(fail("not a regulus checkpoint (bad magic bytes)".into()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(fail(format!("format version {version}; this regulus reads version {VERSION}")));
    }
    let mut rest = &bytes[12..];
    let header = read_section(&mut rest, "header").map_err(fail)?;
    let header: Header = serde_json::from_slice(header).map_err(|e| fail(format!("corrupt header: {e}")))?;
    if header.agent != agent.name() {
        return Err(fail(format!("it holds a {} agent, not {}", header.agent, agent.name())));
    }
    let agent_bytes = read_section(&mut rest, "agent").map_err(fail)?;
    agent.load(&mut &agent_bytes[..]).map_err(|e| fail(format!("agent: {e}")))?;
    let replay_bytes = read_section(&mut rest, "replay").map_err(fail)?;
    let replay = if with_replay && replay_bytes.is_empty() {
        return Err(fail(format!(
            "it holds no replay buffer, so the off-policy {} run cannot continue from it",
            agent.name()
        )));
    } else if with_replay {
        Some(load_replay(&mut &replay_bytes[..]).map_err(|e| fail(format!("replay buffer: {e}")))?)
    } else {
        None
    };
    Ok(Restored { state: header.state, replay })
}
