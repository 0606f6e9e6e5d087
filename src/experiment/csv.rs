//! DESIGN.md's per-episode CSV.

use crate::agent::EpisodeRow;
use std::fmt::Write;

pub const CSV_HEADER: &str = "seed,episode,phase,steps,optimal_steps,return,wrong_drops,duration,truncated,frac_pi,frac_phi,frac_q,optimal_return";

/// The CSV text, header first; fixed decimals so equal runs give equal bytes.
pub fn csv_text(rows: &[EpisodeRow]) -> String {
    let mut out = String::with_capacity(64 * (rows.len() + 1));
    out.push_str(CSV_HEADER);
    out.push('\n');
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{:.4},{},{:.4},{:.4},{:.4},{}",
            r.seed,
            r.episode,
            r.phase,
            r.steps,
            r.optimal_steps,
            r.ret,
            r.wrong_drops,
            r.duration,
            r.truncated,
            r.frac_pi,
            r.frac_phi,
            r.frac_q,
            r.optimal_return
        );
    }
    out
}
