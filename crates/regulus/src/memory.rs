//! Refusing sizes the machine cannot hold before allocating them: a request for more memory
//! than the machine has ends a process with an abort, not an error, so every count that sets
//! an allocation (a batch, a buffer's capacity, a number of episodes or iterations whose
//! results are kept) is checked here first.

use std::sync::OnceLock;

/// What a refused request asked for and what the machine has.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{what} needs {} of memory, more than this machine's {}; ask for less",
    show(*.needed),
    show(*.limit)
)]
pub struct TooLarge {
    /// What the memory was for, with the count that set it.
    pub what: String,
    /// Bytes asked for (saturated at `u64::MAX`).
    pub needed: u64,
    /// The machine's physical memory, in bytes.
    pub limit: u64,
}

fn show(bytes: u64) -> String {
    const GIB: f64 = (1u64 << 30) as f64;
    if bytes as f64 >= 1024.0 * GIB {
        format!("{:.3e} bytes", bytes as f64)
    } else {
        format!("{:.1} GiB", bytes as f64 / GIB)
    }
}

/// The machine's physical memory in bytes: `MemTotal` of `/proc/meminfo` where there is
/// one, else 2⁴⁰ (1 TiB), which still refuses the sizes that can only be mistakes.
pub fn limit() -> u64 {
    static LIMIT: OnceLock<u64> = OnceLock::new();
    *LIMIT.get_or_init(|| {
        let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            kib.checked_mul(1024)
        });
        total.unwrap_or(1 << 40)
    })
}

/// Refuses `count` items of `item_bytes` each when together they exceed the machine's memory.
/// `what` names the count in the message, e.g. "`td3.batch_size` = 100000000000".
pub fn check(count: u64, item_bytes: u64, what: impl FnOnce() -> String) -> Result<(), TooLarge> {
    let needed = count.saturating_mul(item_bytes);
    let limit = limit();
    if needed > limit {
        return Err(TooLarge { what: what(), needed, limit });
    }
    Ok(())
}
