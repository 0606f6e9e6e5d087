//! The rows of the fast (factorised) discriminative path: with one query literal per
//! clause the query variables are independent given the evidence, so each is a group of
//! its own rows, which the hard clauses prune; and a soft clause's feature column over them.

use super::dataset::Dataset;
use crate::mln::compiled::{FastClause, for_each_live};
use crate::mln::database::Database;
use crate::mln::dense::Dense;
use crate::mln::error::MlnError;
use crate::mln::model::Mln;

/// Rows of the fast (factorised) discriminative path: row -> (database, query atom index)
/// or a zero row (the "false" value of a free atom).
pub(crate) struct FastRows {
    pub rows: Vec<Option<(u32, u32)>>,
    pub data: Dataset,
    /// Query-atom base offset of each query predicate (per database).
    pub bases: Vec<Vec<usize>>,
}

/// Builds the per-variable rows of the fast path for each database. Hard clauses remove
/// rows; `soft` lists the fast clauses that are features (feature index = position).
pub(crate) fn fast_rows(
    mln: &Mln,
    dense: &[Dense<'_>],
    qpreds: &[usize],
    hard: &[FastClause],
    train: &[Database],
    names: &[String],
) -> Result<FastRows, MlnError> {
    let mut rows = Vec::new();
    let mut groups = Vec::new();
    let mut bases = Vec::new();
    for (di, d) in dense.iter().enumerate() {
        let (base, nq) = d.query_bases(mln.preds.len(), qpreds);
        let flag = hard_flags(hard, d, &base, nq);
        let bad = |qi: usize, what: &str| {
            let name = names.get(di).map_or("?", |s| s.as_str());
            training_error(&train[di], name, d, mln, qi, qpreds, &base, what)
        };
        let mut out = RowSink {
            di: di as u32,
            rows: &mut rows,
            groups: &mut groups,
        };
        for &q in qpreds {
            match mln.preds[q].functional {
                None => plain_rows(d, q, base[q], &flag, &mut out).map_err(|qi| bad(qi, VIOLATES)),
                Some(fa) => block_rows(mln, d, (q, fa), base[q], &flag, &mut out)
                    .map_err(|(qi, what)| bad(qi, &what)),
            }?;
        }
        bases.push(base);
    }
    let nrows = rows.len();
    Ok(FastRows {
        rows,
        data: Dataset {
            groups,
            nrows,
            cols: Vec::new(),
        },
        bases,
    })
}

/// The error at a query atom whose observed value a hard formula forbids.
const VIOLATES: &str = "the observed value violates a hard formula at";

/// Where `fast_rows` puts one database's rows (each a query atom of database `di`, or None
/// for the false row of a plain atom) and groups (one a variable: its first row, its
/// number of rows, the observed row, a weight).
struct RowSink<'r> {
    di: u32,
    rows: &'r mut Vec<Option<(u32, u32)>>,
    groups: &'r mut Vec<(usize, usize, usize, f64)>,
}

/// What the hard clauses force on each query atom: 1 when a live grounding needs it true,
/// 2 when one needs it false (3 both).
fn hard_flags(hard: &[FastClause], d: &Dense<'_>, base: &[usize], nq: usize) -> Vec<u8> {
    let mut flag = vec![0u8; nq];
    for c in hard {
        for_each_live(c, d, &mut |a| {
            let qi = base[c.q.pred] + a - d.offset[c.q.pred];
            flag[qi] |= if c.qpos { 1 } else { 2 };
        });
    }
    flag
}

/// The rows of plain query predicate `q`: a variable per atom (its false and true rows)
/// unless the hard clauses decide it; Err(atom) when they forbid its observed value.
fn plain_rows(
    d: &Dense<'_>,
    q: usize,
    base: usize,
    flag: &[u8],
    out: &mut RowSink<'_>,
) -> Result<(), usize> {
    let o = d.offset[q];
    for r in 0..d.pred_size(q) {
        let qi = base + r;
        let obs = d.obs[o + r];
        if (obs && flag[qi] & 2 != 0) || (!obs && flag[qi] & 1 != 0) {
            return Err(qi);
        }
        if flag[qi] != 0 {
            continue;
        }
        let start = out.rows.len();
        out.rows.push(None);
        out.rows.push(Some((out.di, qi as u32)));
        out.groups.push((start, 2, start + obs as usize, 1.0));
    }
    Ok(())
}

/// The rows of functional query predicate `q` (functional in argument `fa`): a variable
/// per block, a row per atom the hard clauses allow, none when they decide the block;
/// Err(atom, what) when the block has not exactly one true atom or a hard clause forbids it.
fn block_rows(
    mln: &Mln,
    d: &Dense<'_>,
    (q, fa): (usize, usize),
    base: usize,
    flag: &[u8],
    out: &mut RowSink<'_>,
) -> Result<(), (usize, String)> {
    let o = d.offset[q];
    let stride = d.strides[q][fa];
    let dom = d.consts[mln.type_index(&mln.preds[q].args[fa]).expect("typed")].len();
    for r in 0..d.pred_size(q) {
        if !(r / stride).is_multiple_of(dom) {
            continue;
        }
        let members: Vec<usize> = (0..dom).map(|k| r + k * stride).collect();
        let trues: Vec<usize> = members.iter().copied().filter(|&m| d.obs[o + m]).collect();
        if trues.len() != 1 {
            let what = format!(
                "expected exactly one true atom in the functional block, found {}, at",
                trues.len()
            );
            return Err((base + r, what));
        }
        let t = base + trues[0];
        if flag[t] & 2 != 0 {
            return Err((t, VIOLATES.to_string()));
        }
        let allowed: Vec<usize> = members
            .iter()
            .map(|m| base + m)
            .filter(|&qi| flag[qi] & 2 == 0)
            .collect();
        if allowed.len() < 2 || members.iter().any(|m| flag[base + m] & 1 != 0) {
            continue; // determined by hard formulas: no information
        }
        let start = out.rows.len();
        let obs = start + allowed.iter().position(|&x| x == t).expect("allowed");
        for qi in &allowed {
            out.rows.push(Some((out.di, *qi as u32)));
        }
        out.groups.push((start, allowed.len(), obs, 1.0));
    }
    Ok(())
}

/// A training database that contradicts a hard formula or a functional block at query
/// atom `qi`: at that atom's line when the database was read from a file and lists it.
#[allow(clippy::too_many_arguments)]
fn training_error(
    db: &Database,
    name: &str,
    d: &Dense<'_>,
    mln: &Mln,
    qi: usize,
    qpreds: &[usize],
    base: &[usize],
    what: &str,
) -> MlnError {
    let q = qpreds
        .iter()
        .copied()
        .filter(|&q| base[q] <= qi)
        .max_by_key(|&q| base[q])
        .unwrap_or(qpreds[0]);
    let atom = d.ground_atom(mln, d.offset[q] + qi - base[q]);
    let message = format!("training database {name}: {what} {atom}");
    match db.place_of(&atom.pred, &atom.args) {
        Some(place) => MlnError::InconsistentAt { place, message },
        None => MlnError::Inconsistent(message),
    }
}

/// The feature column of one soft fast clause over the fast rows.
pub(crate) fn fast_column(
    c: &FastClause,
    dense: &[Dense<'_>],
    fr: &FastRows,
    buf: &mut Vec<Vec<f64>>,
) -> Vec<f64> {
    if buf.len() < dense.len() {
        buf.resize(dense.len(), Vec::new());
    }
    for (di, d) in dense.iter().enumerate() {
        let base = &fr.bases[di];
        let nq: usize = d.total; // upper bound of query-atom index
        let delta = &mut buf[di];
        delta.clear();
        delta.resize(nq, 0.0);
        let sign = if c.qpos { 1.0 } else { -1.0 };
        for_each_live(c, d, &mut |a| {
            delta[base[c.q.pred] + a - d.offset[c.q.pred]] += sign;
        });
    }
    fr.rows
        .iter()
        .map(|r| {
            r.map(|(di, qi)| buf[di as usize][qi as usize])
                .unwrap_or(0.0)
        })
        .collect()
}
