//! Property tests: print/parse round trip, exact inference against an independent brute
//! force over all worlds (written against the AST, not the engine's grounder), MC-SAT near
//! exact on small random MLNs, and no panic on arbitrary input.

use proptest::prelude::*;
use sorter::mln::{
    CompiledQuery, Database, Formula, McSatOptions, Mln, Term, WeightedFormula, infer_exact, mcsat,
};
use std::collections::HashMap;

const CONSTS: [&str; 3] = ["A", "B", "C"];

/// The query predicates a case asks for: the plain Q, the functional F, both, or all
/// three with the zero-arity Z (at most 7 atoms, so that the brute force stays small).
fn query_set(qsel: usize) -> &'static [&'static str] {
    match qsel {
        0 => &["Q"],
        1 => &["F"],
        2 => &["Q", "F"],
        _ => &["F", "Q", "Z"],
    }
}

/// `cases` cases from a fixed seed, so that every run (CI's included) tries the same
/// models; cases that once failed are kept in tests/mln_prop.proptest-regressions and
/// tried first.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261214),
        ..ProptestConfig::default()
    }
}
// predicate name, arity, is query, functional
const PREDS: [(&str, usize, bool, bool); 5] = [
    ("Q", 1, true, false),
    ("R", 2, true, false),
    ("F", 1, true, true),
    ("E", 1, false, false),
    ("G", 2, false, false),
];
const HEADER: &str = "t = {A, B, C}\nQ(t)\nR(t, t)\nF(t!)\nE(t)\nG(t, t)\nZ\n";

fn atom() -> impl Strategy<Value = Formula> {
    let term = prop_oneof![
        3 => prop::sample::select(vec!["x", "y"]).prop_map(|v| Term::Var(v.to_string())),
        1 => prop::sample::select(CONSTS.to_vec()).prop_map(|c| Term::Const(c.to_string())),
    ];
    (0..PREDS.len() + 1, prop::collection::vec(term, 2)).prop_map(|(p, ts)| {
        if p == PREDS.len() {
            return Formula::Atom {
                pred: "Z".into(),
                args: vec![],
            };
        }
        let (name, ar, _, _) = PREDS[p];
        Formula::Atom {
            pred: name.into(),
            args: ts.into_iter().take(ar).collect(),
        }
    })
}

fn formula() -> impl Strategy<Value = Formula> {
    connected(atom(), 12)
}

/// Formulas of every connective and quantifier over `leaf` atoms, three levels deep and
/// `size` nodes at most.
fn connected(
    leaf: impl Strategy<Value = Formula> + 'static,
    size: u32,
) -> impl Strategy<Value = Formula> {
    leaf.prop_recursive(3, size, 3, |inner| {
        prop_oneof![
            inner.clone().prop_map(|f| Formula::Not(Box::new(f))),
            prop::collection::vec(inner.clone(), 2..4).prop_map(Formula::And),
            prop::collection::vec(inner.clone(), 2..4).prop_map(Formula::Or),
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| Formula::Implies(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone())
                .prop_map(|(a, b)| Formula::Equiv(Box::new(a), Box::new(b))),
            (inner, any::<bool>()).prop_map(|(f, e)| quantify(f, e)),
        ]
    })
}

fn vars(f: &Formula, out: &mut Vec<String>) {
    match f {
        Formula::Atom { args, .. } => {
            for a in args {
                if let Term::Var(v) = a
                    && !out.contains(v)
                {
                    out.push(v.clone());
                }
            }
        }
        Formula::Not(a) => vars(a, out),
        Formula::And(xs) | Formula::Or(xs) => xs.iter().for_each(|x| vars(x, out)),
        Formula::Implies(a, b) | Formula::Equiv(a, b) => {
            vars(a, out);
            vars(b, out)
        }
        Formula::Exists(_, b) | Formula::Forall(_, b) => vars(b, out),
    }
}

/// Quantifies the first free variable of the body (a quantifier over a variable the body does
/// not use is rejected).
fn quantify(f: Formula, exists: bool) -> Formula {
    let vs = free_vars(&f);
    match vs.first() {
        None => f,
        Some(v) => {
            let v = vec![v.clone()];
            if exists {
                Formula::Exists(v, Box::new(f))
            } else {
                Formula::Forall(v, Box::new(f))
            }
        }
    }
}

fn mln_strategy(allow_hard: bool) -> impl Strategy<Value = Mln> {
    mln_strategy_w(allow_hard, 3.0)
}

fn mln_strategy_w(allow_hard: bool, wmax: f64) -> impl Strategy<Value = Mln> {
    prop::collection::vec((formula(), -wmax..wmax, any::<bool>()), 1..4).prop_map(move |fs| {
        let mut m = Mln::parse(HEADER, "h.mln").unwrap();
        m.set_formulas(
            fs.into_iter()
                .map(|(f, w, hard)| WeightedFormula {
                    formula: f,
                    weight: if hard && allow_hard { None } else { Some(w) },
                })
                .collect(),
        );
        m
    })
}

fn evidence() -> impl Strategy<Value = Vec<(usize, usize, usize, bool)>> {
    prop::collection::vec((3usize..6, 0usize..3, 0usize..3, any::<bool>()), 0..6)
}

/// Evidence on every predicate, query ones included (listed query atoms are fixed, an
/// evidence predicate R is closed world).
fn evidence_all() -> impl Strategy<Value = Vec<(usize, usize, usize, bool)>> {
    prop::collection::vec((0usize..6, 0usize..3, 0usize..3, any::<bool>()), 0..7)
}

fn make_db(m: &Mln, ev: &[(usize, usize, usize, bool)]) -> Database {
    let mut db = Database::new();
    for &(p, a, b, t) in ev {
        if p == 5 {
            db.add("Z", &[], t).unwrap();
            continue;
        }
        let (name, ar, _, _) = PREDS[p];
        let args = [CONSTS[a], CONSTS[b]];
        db.add(name, &args[..ar], t).unwrap();
    }
    let _ = m;
    db
}

// ---- independent brute force over the AST ----

struct World<'a> {
    q: &'a HashMap<(String, Vec<String>), bool>,
    db: &'a Database,
}

fn truth(w: &World<'_>, f: &Formula, env: &mut Vec<(String, String)>) -> bool {
    match f {
        Formula::Atom { pred, args } => {
            let a: Vec<String> = args
                .iter()
                .map(|t| match t {
                    Term::Const(c) => c.clone(),
                    Term::Var(v) => env.iter().rev().find(|(n, _)| n == v).unwrap().1.clone(),
                })
                .collect();
            match w.q.get(&(pred.clone(), a.clone())) {
                Some(&t) => t,
                None => {
                    let r: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
                    w.db.get(pred, &r).unwrap_or(false)
                }
            }
        }
        Formula::Not(a) => !truth(w, a, env),
        Formula::And(xs) => xs.iter().all(|x| truth(w, x, env)),
        Formula::Or(xs) => xs.iter().any(|x| truth(w, x, env)),
        Formula::Implies(a, b) => !truth(w, a, env) || truth(w, b, env),
        Formula::Equiv(a, b) => truth(w, a, env) == truth(w, b, env),
        Formula::Exists(vs, b) | Formula::Forall(vs, b) => {
            let ex = matches!(f, Formula::Exists(..));
            let mut res = !ex;
            for c in CONSTS {
                env.push((vs[0].clone(), c.to_string()));
                let t = truth(w, b, env);
                env.pop();
                if ex && t {
                    res = true;
                }
                if !ex && !t {
                    res = false;
                }
            }
            res
        }
    }
}

type QueryAtom = (String, Vec<String>);
type BruteWorlds = (Vec<QueryAtom>, Vec<f64>, Vec<HashMap<QueryAtom, bool>>);

/// Brute-force marginals of the query atoms: enumerate every assignment of all query
/// atoms, drop those breaking a functional block or listed evidence, weight the rest by
/// exp(sum of weights of true groundings). Formulas and groundings with no query atom
/// are constant and skipped, as the engine documents.
fn brute(m: &Mln, db: &Database, query: &[&str]) -> Vec<(String, f64)> {
    let (atoms, lw, worlds) = brute_worlds(m, db, query);
    if lw.is_empty() {
        return atoms.iter().map(|a| (a.0.clone(), f64::NAN)).collect();
    }
    let mx = lw.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let z: f64 = lw.iter().map(|l| (l - mx).exp()).sum();
    atoms
        .iter()
        .map(|a| {
            let p: f64 = lw
                .iter()
                .zip(&worlds)
                .filter(|(_, q)| q[a])
                .map(|(l, _)| (l - mx).exp() / z)
                .sum();
            let name = if a.1.is_empty() {
                a.0.clone()
            } else {
                format!("{}({})", a.0, a.1.join(","))
            };
            (name, p)
        })
        .collect()
}

/// Every ground atom of the query predicates over `CONSTS` (arity 0 for a name not in
/// `PREDS`).
fn query_atoms(query: &[&str]) -> Vec<(String, Vec<String>)> {
    let mut atoms: Vec<(String, Vec<String>)> = Vec::new();
    for q in query {
        let ar = PREDS.iter().find(|p| p.0 == *q).map(|p| p.1).unwrap_or(0);
        match ar {
            0 => atoms.push((q.to_string(), vec![])),
            1 => CONSTS
                .iter()
                .for_each(|c| atoms.push((q.to_string(), vec![c.to_string()]))),
            _ => {
                for a in CONSTS {
                    for b in CONSTS {
                        atoms.push((q.to_string(), vec![a.to_string(), b.to_string()]));
                    }
                }
            }
        }
    }
    atoms
}

/// Every world allowed by the evidence, the functional block and the hard formulas, with
/// its log-weight (sum of the weights of the true groundings that depend on the query).
fn brute_worlds(m: &Mln, db: &Database, query: &[&str]) -> BruteWorlds {
    let atoms = query_atoms(query);
    let n = atoms.len();
    let mut lw = Vec::new();
    let mut worlds = Vec::new();
    'w: for bits in 0u32..(1 << n) {
        let mut q = HashMap::new();
        for (i, a) in atoms.iter().enumerate() {
            let t = bits >> i & 1 == 1;
            let args: Vec<&str> = a.1.iter().map(|s| s.as_str()).collect();
            if let Some(e) = db.get(&a.0, &args)
                && e != t
            {
                continue 'w;
            }
            q.insert(a.clone(), t);
        }
        if query.contains(&"F")
            && CONSTS
                .iter()
                .filter(|c| q[&("F".to_string(), vec![c.to_string()])])
                .count()
                != 1
        {
            continue;
        }
        let w = World { q: &q, db };
        let mut total = 0.0;
        for f in m.formulas() {
            let mut fv = Vec::new();
            vars(&f.formula, &mut fv);
            // free variables = variables not bound by a quantifier: recompute by grounding
            let free = free_vars(&f.formula);
            let combos = 3usize.pow(free.len() as u32);
            for k in 0..combos {
                let mut env: Vec<(String, String)> = free
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (v.clone(), CONSTS[k / 3usize.pow(i as u32) % 3].to_string()))
                    .collect();
                // skip groundings whose truth does not depend on the query atoms
                if !depends(m, db, &f.formula, &mut env, query) {
                    continue;
                }
                let t = truth(&w, &f.formula, &mut env);
                match f.weight() {
                    Some(wt) => {
                        if t {
                            total += wt;
                        }
                    }
                    None => {
                        if !t {
                            continue 'w;
                        }
                    }
                }
            }
        }
        lw.push(total);
        worlds.push(q);
    }
    (atoms, lw, worlds)
}

fn free_vars(f: &Formula) -> Vec<String> {
    fn go(f: &Formula, bound: &mut Vec<String>, out: &mut Vec<String>) {
        match f {
            Formula::Atom { args, .. } => {
                for a in args {
                    if let Term::Var(v) = a
                        && !bound.contains(v)
                        && !out.contains(v)
                    {
                        out.push(v.clone());
                    }
                }
            }
            Formula::Not(a) => go(a, bound, out),
            Formula::And(xs) | Formula::Or(xs) => xs.iter().for_each(|x| go(x, bound, out)),
            Formula::Implies(a, b) | Formula::Equiv(a, b) => {
                go(a, bound, out);
                go(b, bound, out)
            }
            Formula::Exists(vs, b) | Formula::Forall(vs, b) => {
                let n = bound.len();
                bound.extend(vs.iter().cloned());
                go(b, bound, out);
                bound.truncate(n);
            }
        }
    }
    let mut out = Vec::new();
    go(f, &mut Vec::new(), &mut out);
    out
}

/// Whether the grounding's truth changes with some assignment of the free query atoms that
/// respects the evidence (listed atoms, and the rest of a block with a listed true atom;
/// brute force). A grounding the
/// evidence decides is a constant factor: the engine drops it, hard or soft, as Alchemy
/// (whose hard formulas are large finite weights) does.
fn depends(
    m: &Mln,
    db: &Database,
    f: &Formula,
    env: &mut Vec<(String, String)>,
    query: &[&str],
) -> bool {
    let _ = m;
    // collect the query atoms the grounding can mention (all of them: tiny domains)
    let atoms = query_atoms(query);
    let mut seen = None;
    for bits in 0u32..(1 << atoms.len()) {
        let q: HashMap<_, _> = atoms
            .iter()
            .enumerate()
            .map(|(i, a)| (a.clone(), bits >> i & 1 == 1))
            .collect();
        // a listed true atom of the F block makes the other F atoms false evidence (the
        // block itself decides nothing: a grounding false in every world it allows is an
        // inconsistency, not a constant)
        if query.contains(&"F")
            && CONSTS.iter().any(|c| db.get("F", &[c]) == Some(true))
            && CONSTS.iter().any(|c| {
                db.get("F", &[c]) != Some(true) && q[&("F".to_string(), vec![c.to_string()])]
            })
        {
            continue;
        }
        // listed query atoms are fixed
        if atoms.iter().zip(0..).any(|(a, i)| {
            let args: Vec<&str> = a.1.iter().map(|s| s.as_str()).collect();
            db.get(&a.0, &args)
                .is_some_and(|e| e != (bits >> i & 1 == 1))
        }) {
            continue;
        }
        let t = truth(&World { q: &q, db }, f, env);
        match seen {
            None => seen = Some(t),
            Some(s) if s != t => return true,
            _ => {}
        }
    }
    false
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn print_parse_round_trip(m in mln_strategy(true)) {
        let text = m.to_alchemy();
        let back = Mln::parse(&text, "rt.mln").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(back, m);
    }

    #[test]
    fn arbitrary_input_never_panics(s in "\\PC{0,80}", t in "[A-Za-z(),!=^v.{} +0-9=>-]{0,60}") {
        let _ = Mln::parse(&s, "x.mln");
        let _ = Mln::parse(&t, "x.mln");
        let m = Mln::parse(HEADER, "h.mln").unwrap();
        let _ = Database::parse(&s, "x.db", &m);
        let _ = Database::parse(&t, "x.db", &m);
    }
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn exact_equals_brute_force(m in mln_strategy(false), ev in evidence_all(), qsel in 0usize..4) {
        let query = query_set(qsel);
        let db = make_db(&m, &ev);
        // evidence may list two true atoms of the F block: a clean error, nothing to compare
        let Ok(got) = infer_exact(&m, &db, query, 1 << 16) else { return Ok(()) };
        let want = brute(&m, &db, query);
        prop_assert_eq!(got.len(), want.len());
        for ((a, x), (b, y)) in got.iter().zip(&want) {
            prop_assert_eq!(a.to_string(), b.clone());
            prop_assert!((x - y).abs() < 1e-9, "{}: engine {} brute {}\n{}", a, x, y, m.to_alchemy());
        }
        let cq = CompiledQuery::new(&m, query).unwrap();
        for ((_, x), (_, y)) in cq.marginals(&db).unwrap().iter().zip(&got) {
            prop_assert!((x - y).abs() < 1e-9);
        }
    }
}

// Weights up to 1 here, and a fixed proptest seed (this is a statistical test): with
// strong effective weights (|w| near 3, or several identical groundings) the slice sampler
// keeps a block's value for tens of samples (the formulas that hold are re-selected with
// probability 1 - e^-|w|), so 20000 samples hold only a few hundred effective ones.
proptest! {
    #![proptest_config(ProptestConfig {
        cases: 8,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20261213),
        ..ProptestConfig::default()
    })]

    #[test]
    fn mcsat_near_exact(m in mln_strategy_w(false, 1.0), ev in evidence()) {
        let query: &[&str] = &["Q", "F"];
        let db = make_db(&m, &ev);
        let Ok(exact) = infer_exact(&m, &db, query, 1 << 16) else { return Ok(()) };
        let opts = McSatOptions { samples: 20000, burn_in: 500, seed: 5, ..McSatOptions::default() };
        let s = mcsat(&m, &db, query, &opts).unwrap();
        for ((a, x), (_, y)) in exact.iter().zip(&s) {
            prop_assert!((x - y).abs() < 0.02, "{}: exact {} mcsat {}\n{}", a, x, y, m.to_alchemy());
        }
    }
}

/// Random clauses with exactly one query literal (the compiled query's fast path), some hard.
fn fast_mln() -> impl Strategy<Value = Mln> {
    let qlit = prop::sample::select(vec!["Q(x)", "F(x)", "F(y)", "Z", "Q(A)", "F(B)"]);
    let elit = prop::sample::select(vec!["E(x)", "E(y)", "G(x,y)", "G(y,x)", "G(x,A)", "E(C)"]);
    let clause = (
        qlit,
        any::<bool>(),
        prop::collection::vec((elit, any::<bool>()), 0..3),
        -3.0f64..3.0,
        0..6u8,
    );
    prop::collection::vec(clause, 1..5).prop_map(|cs| {
        let mut text = HEADER.to_string();
        for (q, qs, es, w, h) in cs {
            let mut lits = vec![format!("{}{q}", if qs { "" } else { "!" })];
            for (e, s) in es {
                lits.push(format!("{}{e}", if s { "" } else { "!" }));
            }
            if h == 0 {
                text.push_str(&format!("{}.\n", lits.join(" v ")));
            } else {
                text.push_str(&format!("{w} {}\n", lits.join(" v ")));
            }
        }
        Mln::parse(&text, "fast.mln").unwrap()
    })
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn compiled_fast_path_equals_brute_force(m in fast_mln(), ev in evidence(), qsel in 0usize..3) {
        let query: &[&str] = match qsel { 0 => &["Q", "Z"], 1 => &["F"], _ => &["Q", "F", "Z"] };
        // the fast path needs evidence without query atoms
        let ev: Vec<_> = ev.into_iter().filter(|e| e.0 == 3 || e.0 == 4).collect();
        let db = make_db(&m, &ev);
        let cq = CompiledQuery::new(&m, query).unwrap();
        prop_assert!(cq.is_fast());
        let Ok(got) = cq.marginals(&db) else {
            // hard clauses can rule out every world: the engine says so; the brute force agrees
            let want = brute(&m, &db, query);
            prop_assert!(want.iter().all(|(_, p)| p.is_nan()));
            return Ok(());
        };
        let want = brute(&m, &db, query);
        for ((a, x), (b, y)) in got.iter().zip(&want) {
            prop_assert_eq!(a.to_string(), b.clone());
            prop_assert!((x - y).abs() < 1e-9, "{}: compiled {} brute {}\n{}", a, x, y, m.to_alchemy());
        }
        for ((a, x), (b, y)) in infer_exact(&m, &db, query, 1 << 16).unwrap().iter().zip(&got) {
            prop_assert_eq!(a, b);
            prop_assert!((x - y).abs() < 1e-12);
        }
    }
}

// ---- round trip with random declarations ----

/// Random declarations: per type its constants (possibly none), per predicate its argument
/// types and `!` position, and a random interleaving of the declaration lines.
#[derive(Debug, Clone)]
struct Decls {
    types: Vec<Vec<String>>,
    preds: Vec<(Vec<usize>, Option<usize>)>,
    keys: Vec<u8>,
}

fn decls() -> impl Strategy<Value = Decls> {
    (1usize..4, 1usize..5).prop_flat_map(|(nt, np)| {
        let consts = prop::collection::vec(0usize..4, nt);
        let pred = (
            prop::collection::vec(0..nt, 0..4),
            any::<prop::sample::Index>(),
            any::<bool>(),
        );
        (
            consts,
            prop::collection::vec(pred, np),
            prop::collection::vec(any::<u8>(), nt + np),
        )
            .prop_map(move |(cs, ps, keys)| Decls {
                types: cs
                    .iter()
                    .enumerate()
                    .map(|(t, &n)| {
                        (0..n)
                            // one numeric constant (Alchemy allows them) on type 0
                            .map(|i| {
                                if t == 0 && i == 0 {
                                    "42".to_string()
                                } else {
                                    format!("K{t}x{i}")
                                }
                            })
                            .collect()
                    })
                    .collect(),
                preds: ps
                    .into_iter()
                    .map(|(args, ix, f)| {
                        let func = (f && !args.is_empty()).then(|| ix.index(args.len()));
                        (args, func)
                    })
                    .collect(),
                keys,
            })
    })
}

impl Decls {
    fn text(&self) -> String {
        let mut lines: Vec<(u8, String)> = Vec::new();
        for (t, cs) in self.types.iter().enumerate() {
            if !cs.is_empty() {
                lines.push((self.keys[t], format!("t{t} = {{{}}}", cs.join(", "))));
            }
        }
        for (p, (args, func)) in self.preds.iter().enumerate() {
            let a: Vec<String> = args
                .iter()
                .enumerate()
                .map(|(i, t)| format!("t{t}{}", if *func == Some(i) { "!" } else { "" }))
                .collect();
            let line = if a.is_empty() && p % 2 == 0 {
                format!("P{p}")
            } else {
                format!("P{p}({})", a.join(", "))
            };
            lines.push((self.keys[self.types.len() + p], line));
        }
        lines.sort_by_key(|l| l.0);
        lines.into_iter().map(|l| l.1 + "\n").collect()
    }
}

fn decl_atom(d: &Decls) -> impl Strategy<Value = Formula> + use<> {
    let d = d.clone();
    (
        0..d.preds.len(),
        prop::collection::vec((0usize..4, any::<prop::sample::Index>()), 3),
    )
        .prop_map(move |(p, picks)| {
            let args = d.preds[p]
                .0
                .iter()
                .zip(&picks)
                .map(|(&t, (kind, ix))| match kind {
                    0 => Term::Var(format!("x{t}")),
                    1 => Term::Var(format!("y{t}")),
                    // a constant not declared anywhere joins the argument's type
                    2 => Term::Const(format!("N{t}")),
                    _ if d.types[t].is_empty() => Term::Var(format!("x{t}")),
                    _ => Term::Const(d.types[t][ix.index(d.types[t].len())].clone()),
                })
                .collect();
            Formula::Atom {
                pred: format!("P{p}"),
                args,
            }
        })
}

fn decl_formula(d: &Decls) -> impl Strategy<Value = Formula> + use<> {
    connected(decl_atom(d), 10)
}

fn decl_mln() -> impl Strategy<Value = String> {
    decls().prop_flat_map(|d| {
        let text = d.text();
        (
            Just(text),
            prop::collection::vec((decl_formula(&d), -5.0f64..5.0, 0u8..4), 0..4),
        )
            .prop_map(|(mut text, fs)| {
                for (f, w, h) in fs {
                    let wf = WeightedFormula {
                        formula: f,
                        weight: if h == 0 { None } else { Some(w) },
                    };
                    text.push_str(&format!("{wf}\n"));
                }
                text
            })
    })
}

proptest! {
    #![proptest_config(config(300))]

    /// Any declarations (types with or without constants, arities 0-3, `!` anywhere, lines
    /// in any order) and formulas over them: parse, print, parse gives the same MLN, and
    /// printing is a fixpoint.
    #[test]
    fn random_declarations_round_trip(text in decl_mln()) {
        let m = Mln::parse(&text, "gen.mln").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let printed = m.to_alchemy();
        let back = Mln::parse(&printed, "printed.mln")
            .map_err(|e| TestCaseError::fail(format!("{e}\n{printed}")))?;
        prop_assert_eq!(&back, &m, "input:\n{}\nprinted:\n{}", text, printed);
        prop_assert_eq!(back.to_alchemy(), printed);
    }

    /// `.db` files: print then parse gives the same database (negations, zero arity).
    #[test]
    fn db_round_trip(ev in prop::collection::vec((0usize..6, 0usize..3, 0usize..3, any::<bool>()), 0..12)) {
        let m = Mln::parse(HEADER, "h.mln").unwrap();
        let mut db = Database::new();
        for (p, a, b, t) in ev {
            if p == 5 {
                db.add("Z", &[], t).unwrap();
            } else {
                let (name, ar, _, _) = PREDS[p];
                db.add(name, &[CONSTS[a], CONSTS[b]][..ar], t).unwrap();
            }
        }
        let back = Database::parse(&db.to_db(), "rt.db", &m).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(back, db);
    }
}

// Another proptest block (the shape of the others): its own number of cases.
proptest! {
    #![proptest_config(config(64))]

    /// MaxWalkSAT finds a most probable world: the log-weight of its state, scored by the
    /// brute force, equals the brute-force maximum (hard formulas included; when no world
    /// satisfies them the engine reports an infinite cost).
    #[test]
    fn maxwalksat_finds_a_most_probable_world(m in mln_strategy(true), ev in evidence_all(), qsel in 0usize..4) {
        use sorter::mln::{MaxWalkSatOptions, map_maxwalksat};
        let query = query_set(qsel);
        let db = make_db(&m, &ev);
        let (_, lw, worlds) = brute_worlds(&m, &db, query);
        let Ok((state, cost)) = map_maxwalksat(&m, &db, query, &MaxWalkSatOptions::default()) else {
            // the evidence lists two true atoms of the F block: nothing to compare
            return Ok(());
        };
        if lw.is_empty() {
            prop_assert!(cost.is_infinite(), "no world satisfies the hard formulas, cost {}", cost);
            return Ok(());
        }
        if cost.is_infinite() {
            // The brute force skips every grounding whose truth no query atom can change,
            // contradictions such as `F(y) ^ !F(y).` included; the engine keeps a hard
            // contradiction on query atoms and finds no world. Then exact inference must
            // say the same.
            prop_assert!(
                infer_exact(&m, &db, query, 1 << 16).is_err(),
                "MaxWalkSAT found no world, exact inference did\n{}",
                m.to_alchemy()
            );
            return Ok(());
        }
        let best = lw.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let found = worlds.iter().position(|w| {
            state.iter().all(|(a, t)| w.get(&(a.pred.clone(), a.args.clone())) == Some(t))
        });
        let Some(k) = found else {
            return Err(TestCaseError::fail(format!("MAP state is not an allowed world: {state:?}\n{}", m.to_alchemy())));
        };
        prop_assert!((lw[k] - best).abs() < 1e-9, "MAP log-weight {} vs best {}\n{}", lw[k], best, m.to_alchemy());
        prop_assert!(cost.is_finite());
    }
}

proptest! {
    #![proptest_config(config(64))]

    /// Every algorithm on random models (hard formulas, quantifiers, a functional block)
    /// and random evidence, also on the query predicates, returns a value or a clean
    /// error, never a panic: MC-SAT, MaxWalkSAT, both weight learners and structure learning.
    #[test]
    fn engine_never_panics_on_random_models(m in mln_strategy(true), ev in evidence_all(), ev2 in evidence_all(), qsel in 0usize..4) {
        use sorter::mln::{
            MaxWalkSatOptions, StructureOptions, WeightMethod, WeightOptions, learn_structure,
            learn_weights, map_maxwalksat,
        };
        let query = query_set(qsel);
        let db = make_db(&m, &ev);
        let opts = McSatOptions { samples: 30, burn_in: 5, seed: 1, ..McSatOptions::default() };
        if let Ok(r) = mcsat(&m, &db, query, &opts) {
            prop_assert!(r.iter().all(|(_, p)| (0.0..=1.0).contains(p)));
        }
        let map = MaxWalkSatOptions { max_flips: 2000, ..MaxWalkSatOptions::default() };
        let _ = map_maxwalksat(&m, &db, query, &map);
        // learning: soft copies of the model (random hard formulas and random training
        // worlds rarely agree) and training worlds with exactly one true F atom, so that the
        // learners get past the consistency checks
        let mut soft = m.clone();
        soft.set_formulas(
            m.formulas()
                .iter()
                .map(|f| WeightedFormula { formula: f.formula.clone(), weight: Some(f.weight().unwrap_or(1.0)) })
                .collect(),
        );
        let world = |ev: &[(usize, usize, usize, bool)], f: &str| {
            let kept: Vec<_> = ev.iter().copied().filter(|e| e.0 != 2).collect();
            let mut db = make_db(&soft, &kept);
            db.add("F", &[f], true).unwrap();
            db
        };
        let train = [world(&ev, "A"), world(&ev2, "B")];
        for method in [WeightMethod::Discriminative, WeightMethod::Generative] {
            let o = WeightOptions { method, max_iters: 20, mcsat_samples: 20, max_worlds: 64, ..WeightOptions::default() };
            if let Ok(out) = learn_weights(&soft, &train, query, &o) {
                prop_assert!(out.formulas().iter().all(|f| f.weight().is_none_or(f64::is_finite)));
                prop_assert!(Mln::parse(&out.to_alchemy(), "w.mln").is_ok());
            }
        }
        let s = StructureOptions { max_clauses: 2, beam: 2, ..StructureOptions::default() };
        if let Ok(out) = learn_structure(&soft, &train, query, &s) {
            prop_assert!(Mln::parse(&out.to_alchemy(), "s.mln").is_ok());
        }
    }
}
