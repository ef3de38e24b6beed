//! Which instruction set the engine's kernels run on (the matrix products, the row loops,
//! Adam, tanh): the widest the processor has, or a narrower one named by `REGULUS_ISA` (to
//! time one against the other on the same machine).
//!
//! Every path does the same operations in the same order (each element of a product the
//! same chain of fused multiply-adds, Adam and tanh with none fused), so the choice changes
//! the speed and never the bits.

use std::fmt;
use std::sync::OnceLock;

/// The environment variable that narrows the kernels' instruction set.
pub const ISA_VAR: &str = "REGULUS_ISA";

/// An instruction set of the kernels, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// Plain loops with `f32::mul_add` (a library call on x86 processors without FMA).
    Portable,
    /// 256-bit AVX2 vectors with FMA: 6 × 16 register blocks.
    Avx2,
    /// 512-bit AVX-512F vectors: 8 × 32 register blocks, masked edges.
    Avx512,
}

impl Isa {
    /// Every instruction set, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Portable, Isa::Avx2, Isa::Avx512];

    /// The name `REGULUS_ISA` takes.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Whether this processor can run it.
    pub fn available(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => Isa::Avx2.available() && std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest one this processor can run.
    pub fn widest() -> Isa {
        Isa::ALL.into_iter().rev().find(|isa| isa.available()).unwrap_or(Isa::Portable)
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The instruction set named by `value` (a `REGULUS_ISA` setting), if this processor has it.
pub fn parse_isa(value: &str) -> Result<Isa, String> {
    let names: Vec<&str> = Isa::ALL.iter().map(|isa| isa.name()).collect();
    let isa = Isa::ALL.into_iter().find(|isa| isa.name() == value.trim()).ok_or_else(|| {
        format!("{ISA_VAR}={value:?} is not an instruction set: use one of {}, or unset it", names.join(", "))
    })?;
    if !isa.available() {
        return Err(format!(
            "{ISA_VAR}={value}: this processor lacks it; the widest it has is {}",
            Isa::widest()
        ));
    }
    Ok(isa)
}

/// The instruction set `REGULUS_ISA` asks for (the widest available when unset), or why the
/// setting can't be used. Programs call this at start to report a bad setting.
pub fn isa_from_env() -> Result<Isa, String> {
    match std::env::var(ISA_VAR) {
        Ok(value) if !value.trim().is_empty() => parse_isa(&value),
        Ok(_) | Err(std::env::VarError::NotPresent) => Ok(Isa::widest()),
        Err(std::env::VarError::NotUnicode(_)) => Err(format!("{ISA_VAR} is not UTF-8: unset it")),
    }
}

/// The instruction set the kernels run on, chosen once per process: `REGULUS_ISA` when it
/// names one this processor has, else the widest available (a bad setting is reported by
/// [`isa_from_env`], which the command line calls first).
pub fn isa() -> Isa {
    static CHOSEN: OnceLock<Isa> = OnceLock::new();
    *CHOSEN.get_or_init(|| isa_from_env().unwrap_or_else(|_| Isa::widest()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_ones_say_what_is_allowed() {
        assert_eq!(parse_isa("portable"), Ok(Isa::Portable));
        let err = parse_isa("sse9").unwrap_err();
        assert!(err.contains("portable, avx2, avx512"), "{err}");
        assert!(Isa::widest().available());
        for isa in Isa::ALL {
            if !isa.available() {
                assert!(parse_isa(isa.name()).unwrap_err().contains("lacks it"));
            }
        }
    }
}
