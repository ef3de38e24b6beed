//! Reading a run directory's metric logs back (`episodes.csv`, `updates.csv`,
//! `evaluations.csv`, written by [`crate::train::metrics`]) for the studies' figures.

use super::StudyError;
use std::path::Path;

/// The rows of a CSV file with a header, each cell parsed as f64 (`true`/`false` as 1/0).
fn read_rows(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), StudyError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| StudyError::Io { context: format!("reading {}", path.display()), source: e })?;
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap_or_default().split(',').map(str::to_string).collect();
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let row = line
            .split(',')
            .map(|cell| match cell {
                "true" => Ok(1.0),
                "false" => Ok(0.0),
                c => c.parse::<f64>(),
            })
            .collect::<Result<Vec<f64>, _>>()
            .map_err(|e| StudyError::Config(format!("{} line {}: {e}", path.display(), k + 2)))?;
        rows.push(row);
    }
    Ok((header, rows))
}

fn column(header: &[String], name: &str, path: &Path) -> Result<usize, StudyError> {
    header
        .iter()
        .position(|h| h == name)
        .ok_or_else(|| StudyError::Config(format!("{} has no column `{name}`", path.display())))
}

/// (env step, mean return) of every evaluation of a run.
pub fn evaluations(run: &Path) -> Result<Vec<(f64, f64)>, StudyError> {
    let path = run.join("evaluations.csv");
    let (header, rows) = read_rows(&path)?;
    let (s, r) = (column(&header, "step", &path)?, column(&header, "mean_return", &path)?);
    Ok(rows.iter().map(|row| (row[s], row[r])).collect())
}

/// (env step, success rate) of every evaluation of a run on a task with a goal; empty for a
/// task without one (or a run logged before the column existed).
pub fn evaluation_success(run: &Path) -> Result<Vec<(f64, f64)>, StudyError> {
    let path = run.join("evaluations.csv");
    let (header, rows) = read_rows(&path)?;
    let s = column(&header, "step", &path)?;
    let Some(k) = header.iter().position(|h| h == "success_rate") else { return Ok(Vec::new()) };
    Ok(rows
        .iter()
        .filter(|row| row.get(k).is_some_and(|v| v.is_finite()))
        .map(|row| (row[s], row[k]))
        .collect())
}

/// (episode number, return) of every training episode of a run.
pub fn episode_returns(run: &Path) -> Result<Vec<(f64, f64)>, StudyError> {
    let path = run.join("episodes.csv");
    let (header, rows) = read_rows(&path)?;
    let (e, r) = (column(&header, "episode", &path)?, column(&header, "return", &path)?);
    Ok(rows.iter().map(|row| (row[e], row[r])).collect())
}

/// The mean Q of the sampled batches per training episode (thesis Figs. 11 and 13): the
/// update rows whose step falls in an episode, averaged; episodes without updates (warm-up)
/// are left out.
pub fn mean_q_per_episode(run: &Path) -> Result<Vec<(f64, f64)>, StudyError> {
    let ep_path = run.join("episodes.csv");
    let (eh, episodes) = read_rows(&ep_path)?;
    let (es, en) = (column(&eh, "step", &ep_path)?, column(&eh, "episode", &ep_path)?);
    let up_path = run.join("updates.csv");
    let (uh, updates) = read_rows(&up_path)?;
    let (us, uq) = (column(&uh, "step", &up_path)?, column(&uh, "mean_q", &up_path)?);
    let mut out = Vec::new();
    let mut next = 0;
    let mut previous_end = 0.0;
    for row in &episodes {
        let end = row[es];
        let (mut sum, mut n) = (0.0, 0usize);
        while next < updates.len() && updates[next][us] <= end {
            if updates[next][us] > previous_end {
                sum += updates[next][uq];
                n += 1;
            }
            next += 1;
        }
        if n > 0 {
            out.push((row[en], sum / n as f64));
        }
        previous_end = end;
    }
    Ok(out)
}

/// Per training episode of a run: (env step at its end, terminated, shield interventions).
/// A run logged before the `interventions` column existed reads 0 there.
pub fn episode_safety(run: &Path) -> Result<Vec<(f64, bool, f64)>, StudyError> {
    let path = run.join("episodes.csv");
    let (header, rows) = read_rows(&path)?;
    let (s, t) = (column(&header, "step", &path)?, column(&header, "terminated", &path)?);
    let i = header.iter().position(|h| h == "interventions");
    Ok(rows
        .iter()
        .map(|row| {
            let interventions = i.and_then(|i| row.get(i)).copied().filter(|v| v.is_finite()).unwrap_or(0.0);
            (row[s], row[t] != 0.0, interventions)
        })
        .collect())
}

/// The env step at the end of every training episode of a run.
pub fn episode_ends(run: &Path) -> Result<Vec<(f64, f64)>, StudyError> {
    let path = run.join("episodes.csv");
    let (header, rows) = read_rows(&path)?;
    let (s, e) = (column(&header, "step", &path)?, column(&header, "episode", &path)?);
    Ok(rows.iter().map(|row| (row[s], row[e])).collect())
}

/// (env step, `name`) of every row of a run's update metrics.
pub fn update_column(run: &Path, name: &str) -> Result<Vec<(f64, f64)>, StudyError> {
    let path = run.join("updates.csv");
    let (header, rows) = read_rows(&path)?;
    let (s, k) = (column(&header, "step", &path)?, column(&header, name, &path)?);
    Ok(rows.iter().map(|row| (row[s], row[k])).collect())
}
