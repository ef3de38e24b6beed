//! The processor a figure was measured on, as `lscpu` names it: a speed means little without
//! its model, family and vector extensions, and the machines that run regulus change.

use serde::Serialize;

/// The vector extensions that decide which kernels run, in the order they were added.
const VECTOR_FLAGS: &[&str] =
    &["sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512_bf16"];

/// A processor's identity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Machine {
    /// `model name` (`AMD EPYC 7B13`).
    pub model_name: String,
    /// `cpu family` (25 for Zen 3 and Zen 4, 23 for Zen 1 and 2, 6 for Intel's cores).
    pub family: Option<u32>,
    /// `model`.
    pub model: Option<u32>,
    /// Which of the vector extensions that matter here it has.
    pub vector_flags: Vec<String>,
    /// Logical CPUs this process may use.
    pub cpus: usize,
}

impl Machine {
    /// Reads `/proc/cpuinfo` (Linux; elsewhere only the CPU count is known).
    pub fn detect() -> Self {
        let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        let field = |name: &str| {
            info.lines()
                .filter_map(|l| l.split_once(':'))
                .find(|(k, _)| k.trim() == name)
                .map(|(_, v)| v.trim().to_string())
        };
        let flags = field("flags").unwrap_or_default();
        let have: Vec<&str> = flags.split_whitespace().collect();
        Machine {
            model_name: field("model name").unwrap_or_else(|| std::env::consts::ARCH.to_string()),
            family: field("cpu family").and_then(|v| v.parse().ok()),
            model: field("model").and_then(|v| v.parse().ok()),
            vector_flags: VECTOR_FLAGS.iter().filter(|f| have.contains(f)).map(|f| f.to_string()).collect(),
            cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
    }

    /// One line: `AMD EPYC, family 25, model 1, avx2 fma, 2 CPUs`.
    pub fn describe(&self) -> String {
        let num = |v: Option<u32>| v.map_or("?".into(), |v| v.to_string());
        format!(
            "{}, family {}, model {}, {}, {} CPUs",
            self.model_name,
            num(self.family),
            num(self.model),
            if self.vector_flags.is_empty() { "no vector flags".into() } else { self.vector_flags.join(" ") },
            self.cpus
        )
    }
}
