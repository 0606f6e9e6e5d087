//! The instruction models: MLNs learned from D_pi (one per option kind, as in the paper)
//! and from D_Phi (the binding), their structure searched from unit clauses and the
//! background knowledge alone.

use super::dataset::{PhiExample, PiExample, TrainingData, Verdict};
use super::evidence::{STATE_DECLARATIONS, action_atom, state_database, state_vocabulary};
use super::instruction::{Instruction, pi_reading, point_at};
use crate::domain::{Action, State, Thing};
use crate::mln::{
    CompiledQuery, Database, Mln, MlnError, StructureOptions, VocabularyMap, learn_structure_cached,
};
use caches::Memo;
pub use caches::{ColumnStore, StateEvidence};

mod caches;

/// An option kind's MLN: its target predicate and the background formulas it starts from.
struct KindSpec {
    name: &'static str,
    /// Declaration of the target predicate.
    target: &'static str,
    background: &'static [&'static str],
}

/// A basket is not an object (every model); carrying rules out Pickup.
const COMMON_BACKGROUND: &str = "isBasket(a) => !isObject(a).";

const PI_KINDS: [KindSpec; 4] = [
    KindSpec {
        name: "Pickup",
        target: "Pickup",
        background: &["isCarrying => !Pickup."],
    },
    KindSpec {
        name: "Drop",
        target: "Drop",
        background: &[],
    },
    KindSpec {
        name: "GotoObject",
        target: "GotoObject(thing)",
        background: &[],
    },
    KindSpec {
        name: "GotoBasket",
        target: "GotoBasket(thing)",
        background: &[],
    },
];

/// The single-MLN alternative: which thing the teacher points at, a functional predicate
/// (exactly one), read as an option the way a gesture is.
const GESTURE_KIND: KindSpec = KindSpec {
    name: "Point",
    target: "Point(thing!)",
    background: &[],
};

/// How the pi model is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PiForm {
    /// One MLN per option kind (Pickup, Drop, Goto(object), Goto(basket)), as the paper.
    PerOption,
    /// One MLN with the functional predicate Point(thing!).
    Gesture,
}

crate::named!(PiForm, "a pi model form");

/// The binding: exactly one thing is attended to.
const PHI_KIND: KindSpec = KindSpec {
    name: "Attend",
    target: "Attend(thing!)",
    background: &[],
};

fn seed_mln(spec: &KindSpec) -> Result<Mln, MlnError> {
    let mut text = format!("{STATE_DECLARATIONS}{}\n{COMMON_BACKGROUND}\n", spec.target);
    for b in spec.background {
        text.push_str(b);
        text.push('\n');
    }
    Mln::parse(&text, spec.name)
}

/// The structure search of the instruction models: the engine's defaults, but clauses of
/// up to four literals, the shortest that can say "drop where the basket's colour is the
/// carried object's" (`Drop v !Carrying(a) v !Botat(b) v !colorequal(a,b)`).
pub fn structure_options() -> StructureOptions {
    StructureOptions {
        max_literals: 4,
        ..StructureOptions::default()
    }
}

/// One learned MLN compiled for its target predicate.
#[derive(Clone, Debug)]
pub struct LearnedMln {
    pub name: &'static str,
    pub mln: Mln,
    query: CompiledQuery,
    /// Fingerprint of the examples it was learned from: an MLN whose examples did not
    /// change is not learned again.
    trained_on: u64,
    /// A critic: learned from the options of its kind that rewards judged (target true for
    /// a bonus, false for a penalty), so its marginal is P(this option is right here).
    pub critic: bool,
    /// The clause counts of the structure searches it was learned with, which the MLNs
    /// learned after it share.
    columns: ColumnStore,
    /// Its marginals at every state it was asked about, shared by its copies.
    memo: Memo,
    /// How it reads a state's indexed evidence (None: it is asked with a database).
    vocabulary: Option<VocabularyMap>,
}

/// An MLN's name as shown with its formulas: its kind, or `Drop critic`.
fn title(name: &str, critic: bool) -> String {
    if critic {
        format!("{name} critic")
    } else {
        name.to_string()
    }
}

/// One training example of an MLN: the state, and the target atom when it is true.
type Labelled<'a> = (&'a State, Option<(&'static str, Vec<String>)>);

fn fingerprint(examples: &[Labelled]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = rustc_hash::FxHasher::default();
    for (state, target) in examples {
        state.hash(&mut h);
        target.hash(&mut h);
    }
    examples.len().hash(&mut h);
    h.finish()
}

impl LearnedMln {
    /// Learns the MLN of `spec` from `examples`, or reuses `previous` when it was learned
    /// from the same examples with the same options.
    fn learn(
        spec: &KindSpec,
        examples: &[Labelled],
        opts: &StructureOptions,
        previous: Option<&LearnedMln>,
        critic: bool,
        columns: &ColumnStore,
    ) -> Result<LearnedMln, MlnError> {
        let trained_on = fingerprint(examples);
        if let Some(p) = previous
            .filter(|p| p.name == spec.name && p.critic == critic && p.trained_on == trained_on)
        {
            return Ok(p.clone());
        }
        let train = examples
            .iter()
            .map(|(state, target)| with_target(state, target.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let mln = columns.with_cache(&title(spec.name, critic), |cache| {
            learn_structure_cached(&seed_mln(spec)?, &train, &[spec.name], opts, cache)
        })?;
        LearnedMln::compiled(spec, mln, trained_on, critic, columns.clone())
    }

    fn compiled(
        spec: &KindSpec,
        mln: Mln,
        trained_on: u64,
        critic: bool,
        columns: ColumnStore,
    ) -> Result<LearnedMln, MlnError> {
        let query = CompiledQuery::new(&mln, &[spec.name])?;
        // the target's argument, if any, must be a thing: it is read as one
        let target_of_things = (mln.predicates().iter())
            .find(|p| p.name == spec.name)
            .is_some_and(|p| p.args.iter().all(|t| t == "thing"));
        let vocabulary = target_of_things
            .then(|| query.vocabulary_map(&state_vocabulary()))
            .flatten();
        Ok(LearnedMln {
            name: spec.name,
            query,
            mln,
            trained_on,
            critic,
            columns,
            memo: Memo::default(),
            vocabulary,
        })
    }

    /// An MLN resumed from a saved session: `text` in Alchemy syntax (as `Mln::to_alchemy`
    /// writes it, formulas in their learned order), learned for the kind called `name`
    /// from examples whose fingerprint was `trained_on`.
    pub(crate) fn resume(
        name: &str,
        text: &str,
        file: &str,
        trained_on: u64,
        critic: bool,
    ) -> Result<LearnedMln, MlnError> {
        let spec = PI_KINDS
            .iter()
            .chain([&GESTURE_KIND, &PHI_KIND])
            .find(|s| s.name == name)
            .ok_or_else(|| {
                MlnError::usage(format!(
                    "expected a model of Pickup, Drop, GotoObject, GotoBasket, Point or Attend, found `{name}`"
                ))
            })?;
        let columns = Default::default();
        LearnedMln::compiled(spec, Mln::parse(text, file)?, trained_on, critic, columns)
    }

    /// The compiled query of its target predicate (what `explain` asks why of).
    pub(super) fn query(&self) -> &CompiledQuery {
        &self.query
    }

    pub(crate) fn trained_on(&self) -> u64 {
        self.trained_on
    }

    /// The name shown with its formulas: the option kind, or `Drop critic`.
    pub fn title(&self) -> String {
        title(self.name, self.critic)
    }

    /// The formulas by decreasing |weight|, hard ones first (the paper's Table 1).
    fn by_weight(&self) -> Vec<crate::mln::WeightedFormula> {
        let mut formulas = self.mln.formulas().to_vec();
        let w = |f: &crate::mln::WeightedFormula| f.weight().map_or(f64::INFINITY, f64::abs);
        formulas.sort_by(|a, b| w(b).total_cmp(&w(a)));
        formulas
    }

    /// (weight, formula in Alchemy syntax) by decreasing |weight|; hard formulas first,
    /// with weight infinity.
    pub fn formulas(&self) -> Vec<(f64, String)> {
        self.by_weight()
            .iter()
            .map(|f| match f.weight() {
                Some(w) => (w, f.formula.to_string()),
                None => (f64::INFINITY, format!("{}.", f.formula)),
            })
            .collect()
    }

    /// The MLN in Alchemy syntax, formulas by decreasing |weight|.
    fn to_alchemy(&self) -> String {
        let mut sorted = self.mln.clone();
        sorted.set_formulas(self.by_weight());
        sorted.to_alchemy()
    }
}

/// The examples of one option kind's MLN. A taught option says "this kind here, and no
/// other"; a rewarded or penalised option says only "this option here was right / wrong",
/// so it joins its own kind's data alone (the target atom true or false).
fn per_option_examples<'a>(
    kind: &str,
    taught: &'a [PiExample],
    earned: &'a [PiExample],
) -> Vec<Labelled<'a>> {
    let mut out = Vec::with_capacity(taught.len() + earned.len());
    for e in taught.iter().chain(earned) {
        let atom = action_atom(&e.state, e.action);
        let own = atom.0 == kind;
        let label = match (e.taught, e.verdict, own) {
            (_, Verdict::Penalised, true) => None,
            (_, Verdict::Penalised, false) | (false, _, false) => continue,
            (true, _, false) => None,
            (_, _, true) => Some(atom),
        };
        out.push((&e.state, label));
    }
    out
}

/// The examples of one option kind's critic: its options that a reward judged, taught or
/// earned (the target atom true for a bonus, false for a penalty).
fn judged_examples<'a>(
    kind: &str,
    taught: &'a [PiExample],
    earned: &'a [PiExample],
) -> Vec<Labelled<'a>> {
    taught
        .iter()
        .chain(earned)
        .filter_map(|e| {
            let atom = action_atom(&e.state, e.action);
            (atom.0 == kind).then_some(())?;
            match e.verdict {
                Verdict::Shown => None,
                Verdict::Rewarded => Some((&e.state, Some(atom))),
                Verdict::Penalised => Some((&e.state, None)),
            }
        })
        .collect()
}

fn with_target(state: &State, atom: Option<(&str, Vec<String>)>) -> Result<Database, MlnError> {
    let mut db = state_database(state)?;
    if let Some((pred, args)) = atom {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        db.add(pred, &args, true)?;
    }
    Ok(db)
}

/// The pi model: MLNs whose marginals, normalised over the admissible options, are the
/// policy.
#[derive(Clone, Debug)]
pub struct PiModel {
    pub form: PiForm,
    pub kinds: Vec<LearnedMln>,
    /// One critic per option kind that rewards have penalised at least once.
    pub critics: Vec<LearnedMln>,
}

impl PiModel {
    /// `started(name)` is told as each option kind's search begins. `earned` are the
    /// robot's own rewarded or penalised options; an MLN whose examples are those
    /// `previous` was learned from is reused. Every option kind with a penalised example
    /// also gets a critic.
    pub fn learn(
        form: PiForm,
        examples: &[PiExample],
        earned: &[PiExample],
        opts: &StructureOptions,
        previous: Option<&PiModel>,
        columns: &ColumnStore,
        started: &mut dyn FnMut(&'static str),
    ) -> Result<PiModel, MlnError> {
        let before = |name: &str| {
            previous
                .filter(|p| p.form == form)
                .and_then(|p| p.kinds.iter().find(|k| k.name == name))
        };
        let critics = PI_KINDS
            .iter()
            .filter_map(|spec| {
                let judged = judged_examples(spec.name, examples, earned);
                judged.iter().any(|(_, t)| t.is_none()).then(|| {
                    started(spec.name);
                    let before =
                        previous.and_then(|p| p.critics.iter().find(|k| k.name == spec.name));
                    LearnedMln::learn(spec, &judged, opts, before, true, columns)
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        if form == PiForm::Gesture {
            started(GESTURE_KIND.name);
            // a functional Point cannot say "not this one": penalised options are left out
            let labelled: Vec<Labelled> = examples
                .iter()
                .chain(earned)
                .filter(|e| e.verdict != Verdict::Penalised)
                .map(|e| {
                    let Instruction::Point(x) = point_at(&e.state, e.action) else {
                        unreachable!("point_at points")
                    };
                    (&e.state, Some(("Point", vec![e.state.thing_name(x)])))
                })
                .collect();
            let kinds = vec![LearnedMln::learn(
                &GESTURE_KIND,
                &labelled,
                opts,
                before(GESTURE_KIND.name),
                false,
                columns,
            )?];
            return Ok(PiModel {
                form,
                kinds,
                critics,
            });
        }
        let kinds = PI_KINDS
            .iter()
            .map(|spec| {
                started(spec.name);
                let labelled = per_option_examples(spec.name, examples, earned);
                LearnedMln::learn(spec, &labelled, opts, before(spec.name), false, columns)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PiModel {
            form,
            kinds,
            critics,
        })
    }

    /// P(the option is right here) for each admissible option whose kind has a critic.
    pub fn critic_given(&self, evidence: &mut StateEvidence) -> Vec<(Action, f64)> {
        let state = evidence.state;
        let mut out = Vec::new();
        for critic in &self.critics {
            for &(thing, p) in critic.marginals(evidence).iter() {
                out.extend(option_of(critic.name, thing, state).map(|a| (a, p)));
            }
        }
        out.retain(|(a, _)| state.admissible().contains(*a));
        out
    }

    pub fn distribution(&self, state: &State) -> Vec<(Action, f64)> {
        self.distribution_given(&mut StateEvidence::of(state))
    }

    /// As `distribution`, sharing the state's evidence with the other models.
    pub fn distribution_given(&self, evidence: &mut StateEvidence) -> Vec<(Action, f64)> {
        normalise(self.scores_given(evidence))
    }

    /// Each admissible option's target-atom marginal, before normalisation.
    fn scores_given(&self, evidence: &mut StateEvidence) -> Vec<(Action, f64)> {
        let state = evidence.state;
        let mut scores: Vec<(Action, f64)> = state.admissible().iter().map(|a| (a, 0.0)).collect();
        for kind in &self.kinds {
            for &(thing, p) in kind.marginals(evidence).iter() {
                let Some(action) = option_of(kind.name, thing, state) else {
                    continue;
                };
                if let Some(slot) = scores.iter_mut().find(|(a, _)| *a == action) {
                    slot.1 = p;
                }
            }
        }
        scores
    }
}

/// The option a target atom of the MLN `kind` stands for: `Point(x)` read as a gesture is,
/// `GotoObject` only of objects, `GotoBasket` only of baskets.
fn option_of(kind: &str, thing: Option<Thing>, state: &State) -> Option<Action> {
    match kind {
        "Point" => pi_reading(state, Instruction::Point(thing?)),
        "Pickup" => Some(Action::Pickup),
        "Drop" => Some(Action::Drop),
        "GotoObject" => thing.filter(|t| state.is_object(*t)).map(Action::Goto),
        "GotoBasket" => thing.filter(|t| state.is_basket(*t)).map(Action::Goto),
        _ => None,
    }
}

/// The Phi model's binding MLN: P(Attend(x) | state).
#[derive(Clone, Debug)]
pub struct PhiBinding {
    pub model: LearnedMln,
}

impl PhiBinding {
    pub fn learn(
        examples: &[PhiExample],
        opts: &StructureOptions,
        previous: Option<&PhiBinding>,
        columns: &ColumnStore,
    ) -> Result<PhiBinding, MlnError> {
        let labelled: Vec<Labelled> = examples
            .iter()
            .map(|e| {
                (
                    &e.state,
                    Some(("Attend", vec![e.state.thing_name(e.binding)])),
                )
            })
            .collect();
        Ok(PhiBinding {
            model: LearnedMln::learn(
                &PHI_KIND,
                &labelled,
                opts,
                previous.map(|p| &p.model),
                false,
                columns,
            )?,
        })
    }

    /// (thing, probability) for every thing of the state.
    pub fn binding(&self, state: &State) -> Vec<(Thing, f64)> {
        self.binding_given(&mut StateEvidence::of(state))
    }

    /// As `binding`, sharing the state's evidence with the other models.
    pub fn binding_given(&self, evidence: &mut StateEvidence) -> Vec<(Thing, f64)> {
        let marginals = self.model.marginals(evidence);
        marginals
            .iter()
            .filter_map(|&(t, p)| Some((t?, p)))
            .collect()
    }
}

/// Scales to a distribution; all-zero scores become uniform.
pub fn normalise(mut scores: Vec<(Action, f64)>) -> Vec<(Action, f64)> {
    let z: f64 = scores.iter().map(|(_, p)| p).sum();
    let n = scores.len() as f64;
    for (_, p) in &mut scores {
        *p = if z > 0.0 { *p / z } else { 1.0 / n };
    }
    scores
}

/// Both instruction models, learned together.
#[derive(Clone, Debug)]
pub struct Models {
    pub pi: PiModel,
    pub phi: PhiBinding,
}

/// What both models say about one state.
#[derive(Clone, Debug, Default)]
pub struct ModelOutputs {
    /// The pi model's distribution over the admissible options.
    pub pi: Vec<(Action, f64)>,
    /// P(right) of the admissible options whose kind has a critic.
    pub critic: Vec<(Action, f64)>,
    /// The Phi model's P(Attend(x)) for every thing x.
    pub binding: Vec<(crate::domain::Thing, f64)>,
}

impl Models {
    /// Both models' outputs at `state`, from one translation of the state into evidence.
    pub fn outputs(&self, state: &State) -> ModelOutputs {
        self.outputs_given(&mut StateEvidence::of(state))
    }

    /// As `outputs`, from `evidence` (`StateEvidence::fresh` asks the MLNs afresh).
    pub fn outputs_given(&self, evidence: &mut StateEvidence) -> ModelOutputs {
        ModelOutputs {
            pi: self.pi.distribution_given(evidence),
            critic: self.pi.critic_given(evidence),
            binding: self.phi.binding_given(evidence),
        }
    }

    /// Empties the memos of the MLNs that no later models share: these models are kept
    /// only to explain earlier decisions, and a memo is a cache (its marginals are asked
    /// again if they are needed), so the models a session relearned stop holding the
    /// states they met.
    pub fn forget_unshared_memos(&self) {
        self.all().for_each(|m| m.memo.forget_unless_shared());
    }

    /// The structure searches' counts these models were learned with, for their
    /// relearning.
    pub fn columns(&self) -> ColumnStore {
        self.phi.model.columns.clone()
    }

    /// Model name -> (weight, formula), each by decreasing |weight| (the paper's Table 1).
    pub fn formulas(&self) -> Vec<(String, Vec<(f64, String)>)> {
        self.all().map(|k| (k.title(), k.formulas())).collect()
    }

    /// Every model in Alchemy syntax, formulas by decreasing |weight| (hard ones first),
    /// for `--print-models`.
    pub fn to_alchemy(&self) -> String {
        self.all()
            .map(|k| format!("// ---- {} ----\n{}\n", k.title(), k.to_alchemy()))
            .collect()
    }

    /// The pi model's MLNs, the Phi model's, then the critics.
    fn all(&self) -> impl Iterator<Item = &LearnedMln> {
        self.pi
            .kinds
            .iter()
            .chain(std::iter::once(&self.phi.model))
            .chain(&self.pi.critics)
    }
}

/// Everything model learning needs, owned, so that it can move to a worker thread.
#[derive(Clone, Debug)]
pub struct LearningJob {
    pub form: PiForm,
    pub data: TrainingData,
    pub structure: StructureOptions,
    /// The models in force, whose MLNs are reused where their examples did not change.
    pub previous: Option<Models>,
    /// The structure searches' counts to learn with (see `ColumnStore`).
    pub columns: ColumnStore,
}

impl LearningJob {
    pub fn run(&self, progress: &mut dyn FnMut(&str, f64)) -> Result<Models, MlnError> {
        learn_models_from(
            self.form,
            &self.data,
            &self.structure,
            self.previous.as_ref(),
            &self.columns,
            progress,
        )
    }
}

/// Learns both models; `progress(stage, fraction)` is told as each MLN is done.
pub fn learn_models(
    form: PiForm,
    data: &TrainingData,
    opts: &StructureOptions,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Models, MlnError> {
    learn_models_from(form, data, opts, None, &ColumnStore::default(), progress)
}

/// As `learn_models`, reusing the MLNs of `previous` whose examples did not change, and
/// the structure searches' counts in `columns`.
pub fn learn_models_from(
    form: PiForm,
    data: &TrainingData,
    opts: &StructureOptions,
    previous: Option<&Models>,
    columns: &ColumnStore,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Models, MlnError> {
    if data.pi.is_empty() || data.phi.is_empty() {
        return Err(MlnError::usage(
            "no instructions to learn from: D_pi or D_Phi is empty",
        ));
    }
    let total = if form == PiForm::Gesture {
        2.0
    } else {
        (PI_KINDS.len() + 1) as f64
    };
    let mut done = 0.0;
    let pi = PiModel::learn(
        form,
        &data.pi,
        &data.earned,
        opts,
        previous.map(|m| &m.pi),
        columns,
        &mut |name| {
            progress(name, done / total);
            done += 1.0;
        },
    )?;
    progress("Attend", (total - 1.0) / total);
    let phi = PhiBinding::learn(&data.phi, opts, previous.map(|m| &m.phi), columns)?;
    progress("done", 1.0);
    Ok(Models { pi, phi })
}
