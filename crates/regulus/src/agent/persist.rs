//! Saving and loading what an agent has learned, by declaring it: a list of named networks,
//! each with its Adam state where it has one, then the rest of the agent's state as one
//! length-prefixed JSON value (counters, generators, f32 values as their bits so the round
//! trip is exact). Every agent's `save` and `load` is that declaration and nothing more.
//!
//! The bytes are [`crate::nn::save_to`] per network, in order, then a little-endian u64 length
//! and the JSON. Loading checks each network's shape against the one the agent's config
//! builds, so a checkpoint is never loaded into an agent it does not fit, and refuses a JSON
//! length no agent writes, so a corrupt file cannot make it allocate what the file claims.

use crate::nn::{load_from, save_to, Adam, Mlp, MlpSpec};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::io::{Read, Write};

/// The largest state section an agent writes is a few kilobytes; anything above this is a
/// corrupt or foreign file.
const MAX_STATE_BYTES: u64 = 1 << 30;

/// One network of a saved agent: how it is called in messages, the shape the agent's config
/// builds, and whether an optimizer state must come with it.
pub(crate) struct Slot<'a> {
    /// The network's name in messages ("actor", "target critic 2").
    pub what: String,
    /// The shape the loading agent expects.
    pub spec: &'a MlpSpec,
    /// Whether the network is trained (and so saved with its Adam state).
    pub trained: bool,
}

impl<'a> Slot<'a> {
    /// A trained network, saved with its optimizer state.
    pub fn trained(what: impl Into<String>, spec: &'a MlpSpec) -> Self {
        Self { what: what.into(), spec, trained: true }
    }
    /// A network without an optimizer (a target network).
    pub fn target(what: impl Into<String>, spec: &'a MlpSpec) -> Self {
        Self { what: what.into(), spec, trained: false }
    }
    /// A network saved without an Adam state: its optimizer (RMSprop) is saved with the
    /// agent's own state.
    pub fn weights(what: impl Into<String>, spec: &'a MlpSpec) -> Self {
        Self { what: what.into(), spec, trained: false }
    }
}

/// A network read back by [`load`], with its optimizer state when its slot is trained.
pub(crate) struct Loaded {
    /// The network.
    pub net: Mlp,
    /// Its Adam state (always present for a trained slot).
    pub adam: Option<Adam>,
}

impl Loaded {
    /// The network and its optimizer, for a slot declared trained.
    pub fn trained(self) -> (Mlp, Adam) {
        (self.net, self.adam.expect("load checks that trained networks carry their optimizer"))
    }
}

/// Writes the networks, in order, then `state` as length-prefixed JSON.
pub(crate) fn save<T: Serialize>(
    w: &mut dyn Write,
    nets: &[(&Mlp, Option<&Adam>)],
    state: &T,
) -> std::io::Result<()> {
    let mut w = w;
    for (net, adam) in nets {
        save_to(&mut w, net, *adam).map_err(|e| std::io::Error::other(e.to_string()))?;
    }
    let bytes = serde_json::to_vec(state).map_err(std::io::Error::other)?;
    w.write_all(&(bytes.len() as u64).to_le_bytes())?;
    w.write_all(&bytes)
}

/// Reads what [`save`] wrote for networks declared by `slots`, checking each shape, and the
/// state that follows them.
pub(crate) fn load<T: DeserializeOwned>(
    r: &mut dyn Read,
    slots: &[Slot],
) -> Result<(Vec<Loaded>, T), String> {
    let mut r = r;
    let mut nets = Vec::with_capacity(slots.len());
    for slot in slots {
        let (net, adam) = load_from(&mut r).map_err(|e| format!("{}: {e}", slot.what))?;
        if net.spec() != slot.spec {
            return Err(format!(
                "the saved {} is {:?}, but the config builds {:?}; load it with the run's own config",
                slot.what,
                net.spec(),
                slot.spec
            ));
        }
        if slot.trained && adam.is_none() {
            return Err(format!("{}: the checkpoint has no optimizer state", slot.what));
        }
        nets.push(Loaded { net, adam });
    }
    let mut len = [0u8; 8];
    r.read_exact(&mut len).map_err(|e| format!("agent state: {e}"))?;
    let len = u64::from_le_bytes(len);
    if len > MAX_STATE_BYTES {
        return Err(format!("agent state: a section of {len} bytes is not plausible (corrupt file?)"));
    }
    let mut bytes = vec![0u8; len as usize];
    r.read_exact(&mut bytes).map_err(|e| format!("agent state: {e}"))?;
    let state = serde_json::from_slice(&bytes).map_err(|e| format!("agent state: {e}"))?;
    Ok((nets, state))
}

/// [`load`] for an agent with a fixed set of networks, returned in the slots' order.
pub(crate) fn load_fixed<T: DeserializeOwned, const N: usize>(
    r: &mut dyn Read,
    slots: &[Slot; N],
) -> Result<([Loaded; N], T), String> {
    let (nets, state) = load(r, slots)?;
    let nets = nets.try_into().unwrap_or_else(|_| unreachable!("load reads one network per slot"));
    Ok((nets, state))
}
