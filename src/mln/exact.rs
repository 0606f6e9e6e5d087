//! Exact inference: the unknown variables are split into connected components of the
//! ground network, and each component's worlds are enumerated (a functional block is one
//! variable with one value per atom, not 2^n assignments). A component with more worlds
//! than the limit is refused with an error that points to MC-SAT.

use super::database::Database;
use super::error::MlnError;
use super::ground::next_combination;
use super::model::{GroundAtom, Mln};
use super::network::{Network, find_root, marginals_by};

/// Connected components of variables, each with the ground formulas inside it.
pub(crate) fn components(net: &Network<'_>) -> Vec<(Vec<usize>, Vec<usize>)> {
    let n = net.vars.len();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut buf = Vec::new();
    let mut fvar = Vec::with_capacity(net.formulas.len());
    for g in &net.formulas {
        buf.clear();
        g.expr.atoms(&mut buf);
        let vs: Vec<usize> = buf
            .iter()
            .filter_map(|&a| net.atom_var[a as usize].map(|x| x.0))
            .collect();
        for w in vs.windows(2) {
            let (a, b) = (find_root(&mut parent, w[0]), find_root(&mut parent, w[1]));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
        fvar.push(vs.first().copied());
    }
    let mut comp_of = vec![usize::MAX; n];
    let mut comps: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
    for v in 0..n {
        let r = find_root(&mut parent, v);
        if comp_of[r] == usize::MAX {
            comp_of[r] = comps.len();
            comps.push((Vec::new(), Vec::new()));
        }
        comp_of[v] = comp_of[r];
        comps[comp_of[v]].0.push(v);
    }
    for (gi, fv) in fvar.iter().enumerate() {
        if let Some(v) = fv {
            let c = comp_of[find_root(&mut parent, *v)];
            comps[c].1.push(gi);
        }
    }
    comps
}

/// Number of worlds of a component (saturating).
pub(crate) fn world_count(net: &Network<'_>, vars: &[usize]) -> u128 {
    vars.iter().fold(1u128, |acc, &v| {
        acc.saturating_mul(net.vars[v].size() as u128)
    })
}

/// The number of worlds of variables of these sizes, exactly: the number when it fits in
/// a u128, else as powers (`2^200`, `2^150 x 3^4`).
fn worlds_text(sizes: impl Iterator<Item = usize> + Clone) -> String {
    if let Some(n) = sizes
        .clone()
        .try_fold(1u128, |acc, s| acc.checked_mul(s as u128))
    {
        return n.to_string();
    }
    let mut powers = std::collections::BTreeMap::new();
    for s in sizes.filter(|&s| s > 1) {
        *powers.entry(s).or_insert(0usize) += 1;
    }
    let powers: Vec<String> = powers.iter().map(|(b, e)| format!("{b}^{e}")).collect();
    powers.join(" x ")
}

/// Calls `visit(truth, log_weight)` for every world of the component that satisfies its hard
/// formulas (`truth` holds the world), leaving the variables at value 0 afterwards.
pub(crate) fn enumerate(
    net: &Network<'_>,
    truth: &mut [bool],
    vars: &[usize],
    formulas: &[usize],
    weights: &dyn Fn(usize) -> Option<f64>,
    visit: &mut dyn FnMut(&[bool], f64),
) {
    let mut idx = vec![0usize; vars.len()];
    for &v in vars {
        net.vars[v].set(0, truth);
    }
    loop {
        let mut lw = 0.0;
        let mut ok = true;
        for &gi in formulas {
            let g = &net.formulas[gi];
            let sat = g.expr.eval(truth);
            match weights(g.f) {
                None => {
                    if !sat {
                        ok = false;
                        break;
                    }
                }
                Some(w) => {
                    if sat {
                        lw += w;
                    }
                }
            }
        }
        if ok {
            visit(truth, lw);
        }
        let more = next_combination(
            &mut idx,
            |k| net.vars[vars[k]].size(),
            |k, value| net.vars[vars[k]].set(value, truth),
        );
        if !more {
            return; // every variable was set back to 0 on the way
        }
    }
}

/// Bytes the worlds of one component may take while they are enumerated; however large
/// `--max-worlds` is, exact inference refuses a component whose worlds would take more,
/// before enumerating it.
const KEPT_WORLDS_BYTES: u128 = 1 << 30;

/// Bytes one world of a component of `atoms` atoms is kept in at most: its log-weight and
/// its true atoms.
fn world_bytes(atoms: usize) -> u128 {
    (std::mem::size_of::<f64>() + std::mem::size_of::<Vec<u32>>() + 4 * atoms) as u128
}

/// Exact marginals of a built network.
pub(crate) fn network_marginals(net: &Network<'_>, max_worlds: u64) -> Result<Vec<f64>, MlnError> {
    let comps = components(net);
    for (vars, _) in &comps {
        let wc = world_count(net, vars);
        let worlds = || worlds_text(vars.iter().map(|&v| net.vars[v].size()));
        if wc > max_worlds as u128 {
            return Err(MlnError::TooManyWorlds {
                worlds: worlds(),
                limit: max_worlds,
            });
        }
        let atoms: usize = vars.iter().map(|&v| net.vars[v].atoms.len()).sum();
        let bytes = wc.saturating_mul(world_bytes(atoms));
        if bytes > KEPT_WORLDS_BYTES {
            return Err(MlnError::WorldsPastMemory {
                worlds: worlds(),
                bytes: bytes as f64,
                cap: KEPT_WORLDS_BYTES as f64,
            });
        }
    }
    let mut probs: Vec<f64> = net
        .truth
        .iter()
        .map(|&t| if t { 1.0 } else { 0.0 })
        .collect();
    let mut truth = net.truth.clone();
    for (vars, fs) in &comps {
        let mut lws: Vec<f64> = Vec::new();
        let mut worlds: Vec<Vec<u32>> = Vec::new();
        let atoms: Vec<u32> = vars
            .iter()
            .flat_map(|&v| net.vars[v].atoms.iter().copied())
            .collect();
        enumerate(
            net,
            &mut truth,
            vars,
            fs,
            &|f| net.fweights[f],
            &mut |t, lw| {
                lws.push(lw);
                worlds.push(atoms.iter().copied().filter(|&a| t[a as usize]).collect());
            },
        );
        if lws.is_empty() {
            return Err(MlnError::Inconsistent(
                "no world satisfies the hard formulas given the evidence".into(),
            ));
        }
        let m = lws.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        // weights near f64::MAX can sum past it: then the worlds at +inf share the mass
        let rel = |l: f64| {
            if m == f64::INFINITY {
                f64::from(u8::from(l == m))
            } else {
                (l - m).exp()
            }
        };
        let z: f64 = lws.iter().map(|&l| rel(l)).sum();
        for &a in &atoms {
            probs[a as usize] = 0.0;
        }
        for (lw, trues) in lws.iter().zip(&worlds) {
            let p = rel(*lw) / z;
            for &a in trues {
                probs[a as usize] += p;
            }
        }
    }
    Ok(probs)
}

/// Exact marginals of every atom of the query predicates given the evidence. Evidence
/// predicates are closed world; listed query atoms are fixed. Refuses (naming MC-SAT) when
/// a connected component has more than `max_worlds` worlds.
pub fn infer_exact(
    mln: &Mln,
    evidence: &Database,
    query: &[&str],
    max_worlds: u64,
) -> Result<Vec<(GroundAtom, f64)>, MlnError> {
    marginals_by(mln, evidence, query, |net| {
        network_marginals(net, max_worlds)
    })
}
