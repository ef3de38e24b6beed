//! Checkpoints: one file holding everything a run needs to continue bit-exactly.
//!
//! Layout (little-endian): magic `RGCKPT\0\0`, format version (u32), then three sections,
//! each a u64 byte length followed by its bytes: a JSON header (the [`LoopState`] and the
//! agent's name), the agent's own bytes ([`Agent::save`]), the replay buffer's bytes (empty
//! for on-policy agents, which keep none). Last comes the CRC-32C (u32) of every byte before
//! it, and nothing after it.
//!
//! The checksum is verified before anything in the file is believed: a resume trims the run's
//! CSV logs to the header's step, so an unverified header could delete rows. The file is
//! written atomically ([`crate::files::write_atomic`]), so a crash mid-write leaves the
//! previous checkpoint intact.

use super::{io_err, write_file, LoopState, TrainError};
use crate::agent::Agent;
use crate::replay::{load_replay, ReplayBuffer};
use std::io::Read;
use std::path::Path;

const MAGIC: &[u8; 8] = b"RGCKPT\0\0";
/// 2 added the whole-file checksum; version 1 files carry none and are refused.
const VERSION: u32 = 2;
const PREAMBLE: usize = 12;
const CHECKSUM: usize = 4;

#[derive(serde::Serialize, serde::Deserialize)]
struct Header {
    agent: String,
    state: LoopState,
}

fn section(out: &mut Vec<u8>, bytes: &[u8]) {
    out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    out.extend_from_slice(bytes);
}

/// The file's bytes for this agent, replay buffer (off-policy agents) and loop state.
pub fn encode(
    agent: &dyn Agent,
    replay: Option<&dyn ReplayBuffer>,
    state: &LoopState,
) -> Result<Vec<u8>, TrainError> {
    let header = serde_json::to_vec(&Header { agent: agent.name().to_string(), state: state.clone() })
        .map_err(|e| TrainError::Config(format!("the checkpoint header cannot be written: {e}")))?;
    let mut agent_bytes = Vec::new();
    agent.save(&mut agent_bytes).map_err(io_err("serializing the agent"))?;
    let mut replay_bytes = Vec::new();
    if let Some(replay) = replay {
        replay.save(&mut replay_bytes).map_err(io_err("serializing the replay buffer"))?;
    }
    let mut out =
        Vec::with_capacity(PREAMBLE + 24 + header.len() + agent_bytes.len() + replay_bytes.len() + CHECKSUM);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    section(&mut out, &header);
    section(&mut out, &agent_bytes);
    section(&mut out, &replay_bytes);
    let crc = crc32c::crc32c(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

/// Saves the agent, its replay buffer (off-policy agents) and the loop state to `path`,
/// atomically.
pub fn save(
    path: &Path,
    agent: &dyn Agent,
    replay: Option<&dyn ReplayBuffer>,
    state: &LoopState,
) -> Result<(), TrainError> {
    write_file(path, &encode(agent, replay, state)?)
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
    let len = u64::from_le_bytes(len.try_into().expect("8 bytes"));
    if len > rest.len() as u64 {
        return Err(format!(
            "the {what} section says it holds {len} bytes but only {} remain (a truncated or \
             corrupt file)",
            rest.len()
        ));
    }
    let (data, rest) = rest.split_at(len as usize);
    *bytes = rest;
    Ok(data)
}

/// The three sections of a checkpoint file, checked for shape and checksum; nothing in them
/// is interpreted yet.
fn verified_sections(bytes: &[u8]) -> Result<[&[u8]; 3], String> {
    if bytes.len() < PREAMBLE || &bytes[..8] != MAGIC {
        return Err("not a regulus checkpoint (bad magic bytes)".into());
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version == 1 {
        return Err("format version 1, written by a regulus without checkpoint checksums; this \
                    regulus reads version 2: finish the run with the regulus that began it, or \
                    start it again"
            .into());
    }
    if version != VERSION {
        return Err(format!("format version {version}; this regulus reads version {VERSION}"));
    }
    let mut rest = &bytes[PREAMBLE..];
    let header = read_section(&mut rest, "header")?;
    let agent = read_section(&mut rest, "agent")?;
    let replay = read_section(&mut rest, "replay")?;
    match rest.len() {
        CHECKSUM => {}
        n if n < CHECKSUM => return Err("the file ends inside its checksum (truncated file)".into()),
        n => {
            return Err(format!(
                "{} bytes follow the checksum; a checkpoint ends with it (appended to, or corrupt)",
                n - CHECKSUM
            ))
        }
    }
    let body = bytes.len() - CHECKSUM;
    let stored = u32::from_le_bytes(bytes[body..].try_into().expect("4 bytes"));
    let actual = crc32c::crc32c(&bytes[..body]);
    if stored != actual {
        return Err(format!(
            "its checksum does not match its contents (stored {stored:08x}, computed {actual:08x}): \
             the file was changed or damaged after it was written; resume from a copy, or start \
             the run again"
        ));
    }
    Ok([header, agent, replay])
}

/// Loads a checkpoint into `agent` (built with the run's config) and returns the rest; with
/// `with_replay`, the replay buffer it must hold.
pub fn load(path: &Path, agent: &mut dyn Agent, with_replay: bool) -> Result<Restored, TrainError> {
    let fail = |message: String| TrainError::Checkpoint { path: path.to_path_buf(), message };
    let mut file = std::fs::File::open(path).map_err(|e| fail(format!("cannot open it: {e}")))?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes).map_err(|e| fail(format!("cannot read it: {e}")))?;
    decode(&bytes, agent, with_replay).map_err(fail)
}

/// [`load`] from the file's bytes.
pub fn decode(bytes: &[u8], agent: &mut dyn Agent, with_replay: bool) -> Result<Restored, String> {
    let [header, agent_bytes, replay_bytes] = verified_sections(bytes)?;
    let header: Header = serde_json::from_slice(header).map_err(|e| format!("corrupt header: {e}"))?;
    if header.agent != agent.name() {
        return Err(format!("it holds a {} agent, not {}", header.agent, agent.name()));
    }
    agent.load(&mut &agent_bytes[..]).map_err(|e| format!("agent: {e}"))?;
    let replay = if with_replay && replay_bytes.is_empty() {
        return Err(format!(
            "it holds no replay buffer, so the off-policy {} run cannot continue from it",
            agent.name()
        ));
    } else if with_replay {
        Some(load_replay(&mut &replay_bytes[..]).map_err(|e| format!("replay buffer: {e}"))?)
    } else {
        None
    };
    Ok(Restored { state: header.state, replay })
}

/// The loop state a checkpoint holds (its checksum verified), without building the agent:
/// what a listing of runs reads.
pub fn read_state(path: &Path) -> Result<LoopState, TrainError> {
    let fail = |message: String| TrainError::Checkpoint { path: path.to_path_buf(), message };
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read it: {e}")))?;
    let [header, _, _] = verified_sections(&bytes).map_err(fail)?;
    let header: Header = serde_json::from_slice(header).map_err(|e| fail(format!("corrupt header: {e}")))?;
    Ok(header.state)
}
