//! The slides' noise and γ table in a reproduction: value iteration over the sweep of
//! [`crate::study::noise_gamma`], the same at every scale (it trains nothing and takes well
//! under a second).

use super::finding::Finding;
use super::plan::Budget;
use crate::study::noise_gamma::{self as study, Behaviour, Exit, NoiseGamma, NoiseGammaConfig};
use crate::study::verdict::{Claim, Side};
use crate::study::StudyError;
use std::fmt::Write as _;

/// The sweep at its default grid.
pub fn run() -> Result<NoiseGamma, StudyError> {
    study::run(&NoiseGammaConfig::default())
}

/// `noise_gamma.csv`: every swept point.
pub fn tables(result: &NoiseGamma) -> Vec<(String, String)> {
    vec![("noise_gamma.csv".into(), result.csv())]
}

/// One finding per row of the slides' table: the share of the quadrant's swept points whose
/// optimal policy behaves as the row says is above one half.
pub fn findings(result: &NoiseGamma) -> Vec<Finding> {
    result
        .rows
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let inside: Vec<&crate::study::noise_gamma::Point> =
                result.points.iter().filter(|p| v.row.covers(p)).collect();
            let share = inside.iter().filter(|p| p.behaviour == v.row.behaviour).count() as f64
                / inside.len().max(1) as f64;
            Finding::all(
                format!("noise-gamma-{}", k + 1),
                format!(
                    "{:?} noise, {:?} γ: {} ({})",
                    v.row.noise,
                    v.row.gamma,
                    v.row.claim,
                    v.row.behaviour.describe()
                ),
                vec![Claim::exact(
                    "share of the quadrant's swept points with that behaviour",
                    share,
                    Side::Above,
                    0.5,
                )],
                format!(
                    "most common there: {} ({:.0} % of {} points)",
                    v.observed.describe(),
                    100.0 * v.share,
                    v.points
                ),
            )
        })
        .collect()
}

/// A letter per behaviour for the text map: upper case risks the negative exits.
fn letter(b: Behaviour) -> char {
    let c = match b.exit {
        Exit::Close => 'c',
        Exit::Distant => 'd',
        Exit::Negative => 'n',
        Exit::None => '.',
    };
    if b.risky {
        c.to_ascii_uppercase()
    } else {
        c
    }
}

/// The report's section 4b.
pub fn section(s: &mut String, result: &NoiseGamma, budget: &Budget, findings: &[Finding]) {
    let _ = writeln!(s, "## 4b. Value iteration: the effect of noise and γ (slides)\n");
    let _ = writeln!(
        s,
        "The slides' 4×4 gridworld has a single +1 exit, so it cannot show a preference between a close and a distant \
         one: the sweep runs value iteration on the classic bridge/cliff layout instead (a close +1, a distant +10, a \
         row of −10 exits along the bottom, living reward 0) at {} noise values in [0, 0.5] and {} values of γ in \
         (0, 1), and reads each optimal policy's intended path from the start. Low noise is ≤ 0.1 and high ≥ 0.3; \
         low γ is ≤ 0.5 and high ≥ 0.8. The same at every scale (`regulus study gridworld-noise-gamma` draws the \
         phase diagram).\n",
        {
            let mut n: Vec<f64> = result.points.iter().map(|p| p.noise).collect();
            n.dedup();
            n.len()
        },
        result.points.iter().filter(|p| p.noise == result.points[0].noise).count()
    );
    s.push_str(&result.table());
    s.push('\n');
    // The phase map: γ down the rows (highest first), noise across.
    let mut gammas: Vec<f64> = result.points.iter().map(|p| p.gamma).collect();
    gammas.sort_by(|a, b| b.total_cmp(a));
    gammas.dedup();
    let _ = writeln!(
        s,
        "The behaviour at each point (rows γ from {} down to {}, columns noise from 0 to 0.5; c close +1, d distant \
         +10, . no exit; upper case: the path runs along the −10 exits):\n\n```",
        gammas.first().copied().unwrap_or(f64::NAN),
        gammas.last().copied().unwrap_or(f64::NAN)
    );
    for g in &gammas {
        let row: String =
            result.points.iter().filter(|p| p.gamma == *g).map(|p| letter(p.behaviour)).collect();
        let _ = writeln!(s, "γ {g:<5} {row}");
    }
    s.push_str("```\n\n");
    super::report::finding_rows(s, findings, "noise-gamma", &budget.name);
}
