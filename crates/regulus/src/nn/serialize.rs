//! The network file: a versioned little-endian binary format holding an MLP's spec and
//! parameters and, optionally, its Adam state, so that training resumes exactly.
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | magic `RGLS-NN\0` | 8 bytes |
//! | 8 | format version (1, or 2 for a network with layer normalization) | u32 |
//! | 12 | flags (bit 0: Adam state follows the parameters) | u32 |
//! | 16 | input width | u32 |
//! | 20 | output width | u32 |
//! | 24 | hidden activation, output activation (0 ReLU, 1 tanh, 2 identity), layer normalization (version 2: 0 or 1; version 1: 0), a zero byte | 4 × u8 |
//! | 28 | number of hidden layers `h` | u32 |
//! | 32 | hidden widths | `h` × u32 |
//! | | number of parameters `n` | u64 |
//! | | parameters, in [`Mlp::params`] order | `n` × f32 |
//! | | if Adam: lr, β₁, β₂, ε | 4 × f32 |
//! | | if Adam: step count | u64 |
//! | | if Adam: first moment `m`, then second moment `v` | 2`n` × f32 |
//! | | FNV-1a 64 checksum of every byte before it | u64 |
//!
//! Version 2 only adds the layer-normalization byte (whose parameters are part of
//! [`Mlp::params`]). A network without layer normalization is still written as version 1,
//! byte for byte as before, so builds that read only version 1 keep reading it; this build
//! reads both, and an older build refuses a version-2 file with
//! [`NnError::UnsupportedVersion`].
//!
//! Reading never panics on a bad file: a wrong magic, an unknown version, a file cut short
//! (the error says how many bytes were expected and found), a parameter count that does not
//! match the spec, or a checksum that does not match each give their own [`NnError`].
//! [`load_from`] reads exactly one network, so several can follow each other in one stream.

use std::fs::File;
use std::io::{BufReader, ErrorKind, Read, Write};
use std::path::Path;

use super::{Activation, Adam, AdamConfig, Mlp, MlpSpec, NnError};

/// The first 8 bytes of every network file.
pub const MAGIC: [u8; 8] = *b"RGLS-NN\0";
/// The newest format version this build writes and reads (it reads every version from 1;
/// see the module docs for what each holds).
pub const FORMAT_VERSION: u32 = 2;

const FLAG_ADAM: u32 = 1;
/// More hidden layers than this is taken for a corrupted header, not a network.
const MAX_HIDDEN_LAYERS: u32 = 1024;
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn fnv1a(mut hash: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        hash = (hash ^ b as u64).wrapping_mul(FNV_PRIME);
    }
    hash
}

/// Forwards bytes to the writer and hashes them on the way.
struct HashWriter<'a, W: Write> {
    inner: &'a mut W,
    hash: u64,
}

impl<W: Write> HashWriter<'_, W> {
    fn put(&mut self, bytes: &[u8]) -> Result<(), NnError> {
        self.hash = fnv1a(self.hash, bytes);
        self.inner.write_all(bytes)?;
        Ok(())
    }

    fn put_f32s(&mut self, values: &[f32]) -> Result<(), NnError> {
        let mut buf = [0u8; 4096];
        for chunk in values.chunks(buf.len() / 4) {
            for (b, v) in buf.chunks_exact_mut(4).zip(chunk) {
                b.copy_from_slice(&v.to_le_bytes());
            }
            self.put(&buf[..chunk.len() * 4])?;
        }
        Ok(())
    }
}

/// Writes `mlp` (and `adam`, if given) to `w` in the network file format.
///
/// Errors if `adam` is for a different number of parameters, or if writing fails.
pub fn save_to(w: &mut impl Write, mlp: &Mlp, adam: Option<&Adam>) -> Result<(), NnError> {
    if let Some(a) = adam {
        if a.num_params() != mlp.num_params() {
            return Err(NnError::SizeMismatch {
                what: "Adam state",
                expected: mlp.num_params() as u64,
                found: a.num_params() as u64,
            });
        }
    }
    let spec = mlp.spec();
    let width = |x: usize| {
        u32::try_from(x)
            .map_err(|_| NnError::InvalidSpec(format!("width {x} does not fit the file format's u32")))
    };
    let mut out = HashWriter { inner: w, hash: FNV_OFFSET };
    out.put(&MAGIC)?;
    // The oldest version that holds the network, so older builds read what they can.
    let version: u32 = if spec.layer_norm { 2 } else { 1 };
    out.put(&version.to_le_bytes())?;
    out.put(&(if adam.is_some() { FLAG_ADAM } else { 0 }).to_le_bytes())?;
    out.put(&width(spec.input)?.to_le_bytes())?;
    out.put(&width(spec.output)?.to_le_bytes())?;
    out.put(&[spec.activation.code(), spec.output_activation.code(), spec.layer_norm as u8, 0])?;
    out.put(&width(spec.hidden.len())?.to_le_bytes())?;
    for &h in &spec.hidden {
        out.put(&width(h)?.to_le_bytes())?;
    }
    out.put(&(mlp.num_params() as u64).to_le_bytes())?;
    out.put_f32s(mlp.params())?;
    if let Some(a) = adam {
        let c = a.config();
        for x in [c.lr, c.beta1, c.beta2, c.eps] {
            out.put(&x.to_le_bytes())?;
        }
        out.put(&a.step_count().to_le_bytes())?;
        out.put_f32s(a.first_moment())?;
        out.put_f32s(a.second_moment())?;
    }
    let hash = out.hash;
    out.inner.write_all(&hash.to_le_bytes())?;
    Ok(())
}

/// Reads bytes, hashes them, counts them, and turns an early end of file into
/// [`NnError::Truncated`].
struct HashReader<'a, R: Read> {
    inner: &'a mut R,
    hash: u64,
    /// Bytes consumed so far.
    pos: u64,
    /// The file's full length once the header has told it, else 0.
    expected: u64,
}

impl<R: Read> HashReader<'_, R> {
    fn take(&mut self, buf: &mut [u8]) -> Result<(), NnError> {
        let mut got = 0;
        while got < buf.len() {
            match self.inner.read(&mut buf[got..]) {
                Ok(0) => {
                    let found = self.pos + got as u64;
                    let expected = self.expected.max(self.pos + buf.len() as u64);
                    return Err(NnError::Truncated { expected, found });
                }
                Ok(n) => got += n,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        self.pos += buf.len() as u64;
        self.hash = fnv1a(self.hash, buf);
        Ok(())
    }

    fn u32(&mut self) -> Result<u32, NnError> {
        let mut b = [0u8; 4];
        self.take(&mut b)?;
        Ok(u32::from_le_bytes(b))
    }

    fn u64(&mut self) -> Result<u64, NnError> {
        let mut b = [0u8; 8];
        self.take(&mut b)?;
        Ok(u64::from_le_bytes(b))
    }

    fn f32(&mut self) -> Result<f32, NnError> {
        Ok(f32::from_bits(self.u32()?))
    }

    /// Reads `n` floats in chunks, so that a corrupted count cannot make us allocate more
    /// memory than the file really holds.
    fn f32s(&mut self, n: usize) -> Result<Vec<f32>, NnError> {
        let mut values = Vec::new();
        let mut buf = [0u8; 8192];
        let mut left = n;
        while left > 0 {
            let k = left.min(buf.len() / 4);
            self.take(&mut buf[..k * 4])?;
            values.extend(buf[..k * 4].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])));
            left -= k;
        }
        Ok(values)
    }
}

fn activation(code: u8, which: &str) -> Result<Activation, NnError> {
    Activation::from_code(code).ok_or_else(|| {
        NnError::Corrupt(format!(
            "unknown {which} activation code {code} (known: 0 ReLU, 1 tanh, 2 identity)"
        ))
    })
}

/// Reads one network (and its Adam state, if the file has one) from `r`, consuming exactly
/// the bytes [`save_to`] wrote.
pub fn load_from(r: &mut impl Read) -> Result<(Mlp, Option<Adam>), NnError> {
    let mut rd = HashReader { inner: r, hash: FNV_OFFSET, pos: 0, expected: 0 };
    let mut magic = [0u8; 8];
    rd.take(&mut magic)?;
    if magic != MAGIC {
        return Err(NnError::NotNetworkFile { found: magic });
    }
    let version = rd.u32()?;
    if !(1..=FORMAT_VERSION).contains(&version) {
        return Err(NnError::UnsupportedVersion { found: version, supported: FORMAT_VERSION });
    }
    let flags = rd.u32()?;
    if flags & !FLAG_ADAM != 0 {
        return Err(NnError::Corrupt(format!("unknown flag bits {flags:#x}")));
    }
    let has_adam = flags & FLAG_ADAM != 0;
    let input = rd.u32()? as usize;
    let output = rd.u32()? as usize;
    let mut codes = [0u8; 4];
    rd.take(&mut codes)?;
    let layer_norm = match (version, codes[2]) {
        (_, 0) => false,
        (2.., 1) => true,
        (v, c) => {
            return Err(NnError::Corrupt(format!(
                "layer-normalization byte {c} in a version-{v} file (version 1: 0; version 2: 0 or 1)"
            )))
        }
    };
    let n_hidden = rd.u32()?;
    if n_hidden > MAX_HIDDEN_LAYERS {
        return Err(NnError::Corrupt(format!(
            "{n_hidden} hidden layers (at most {MAX_HIDDEN_LAYERS} are accepted)"
        )));
    }
    let hidden = (0..n_hidden).map(|_| rd.u32().map(|h| h as usize)).collect::<Result<Vec<_>, _>>()?;
    let spec = MlpSpec {
        input,
        hidden,
        output,
        activation: activation(codes[0], "hidden")?,
        output_activation: activation(codes[1], "output")?,
        layer_norm,
    };
    spec.validate()?;
    let n = spec.num_params();
    let stored_n = rd.u64()?;
    if stored_n != n as u64 {
        return Err(NnError::SizeMismatch { what: "parameters", expected: n as u64, found: stored_n });
    }
    let body = 4 * n as u64 + if has_adam { 16 + 8 + 8 * n as u64 } else { 0 };
    rd.expected = rd.pos + body + 8;

    let params = rd.f32s(n)?;
    let adam = if has_adam {
        let config = AdamConfig { lr: rd.f32()?, beta1: rd.f32()?, beta2: rd.f32()?, eps: rd.f32()? };
        let step = rd.u64()?;
        let m = rd.f32s(n)?;
        let v = rd.f32s(n)?;
        Some(Adam::from_state(config, step, m, v))
    } else {
        None
    };
    let computed = rd.hash;
    let stored = rd.u64()?;
    if stored != computed {
        return Err(NnError::Checksum { stored, computed });
    }
    let mlp = Mlp::from_params(spec, params)?;
    Ok((mlp, adam))
}

/// Saves to `path` atomically ([`crate::files::write_atomic`]): a crash leaves either the old
/// file or the new one, never half of one.
pub fn save(path: impl AsRef<Path>, mlp: &Mlp, adam: Option<&Adam>) -> Result<(), NnError> {
    let path = path.as_ref();
    let mut bytes = Vec::new();
    let result = save_to(&mut bytes, mlp, adam)
        .and_then(|()| crate::files::write_atomic(path, &bytes).map_err(NnError::from));
    result.map_err(|e: NnError| NnError::File { path: path.to_path_buf(), source: Box::new(e) })
}

/// Loads the network file at `path`; bytes after the network are an error (a file holds
/// one network; use [`load_from`] on a stream of several).
pub fn load(path: impl AsRef<Path>) -> Result<(Mlp, Option<Adam>), NnError> {
    let path = path.as_ref();
    let result = (|| {
        let mut r = BufReader::new(File::open(path)?);
        let loaded = load_from(&mut r)?;
        let mut rest = Vec::new();
        r.read_to_end(&mut rest)?;
        if !rest.is_empty() {
            return Err(NnError::Corrupt(format!("{} bytes follow the end of the network", rest.len())));
        }
        Ok(loaded)
    })();
    result.map_err(|e| NnError::File { path: path.to_path_buf(), source: Box::new(e) })
}
