//! The instruction models: MLNs learned from D_pi (one per option kind, as in the paper)
//! and from D_Phi (the binding), their structure searched from unit clauses and the
//! background knowledge alone.

use super::dataset::{PhiExample, PiExample, TrainingData};
use super::evidence::{STATE_DECLARATIONS, action_atom, state_database};
use super::instruction::{Instruction, pi_reading, point_at};
use crate::domain::{Action, State};
use crate::mln::{CompiledQuery, Database, Mln, MlnError, StructureOptions, learn_structure};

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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PiForm {
    /// One MLN per option kind (Pickup, Drop, Goto(object), Goto(basket)), as the paper.
    PerOption,
    /// One MLN with the functional predicate Point(thing!).
    Gesture,
}

impl std::str::FromStr for PiForm {
    type Err = String;
    fn from_str(s: &str) -> Result<PiForm, String> {
        match s {
            "per-option" => Ok(PiForm::PerOption),
            "gesture" => Ok(PiForm::Gesture),
            _ => Err(format!(
                "expected a pi model form per-option or gesture, found `{s}`"
            )),
        }
    }
}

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

/// One learned MLN compiled for its target predicate.
#[derive(Clone, Debug)]
pub struct LearnedMln {
    pub name: &'static str,
    pub mln: Mln,
    query: CompiledQuery,
}

impl LearnedMln {
    fn learn(
        spec: &KindSpec,
        train: &[Database],
        opts: &StructureOptions,
    ) -> Result<LearnedMln, MlnError> {
        let mln = learn_structure(&seed_mln(spec)?, train, &[spec.name], opts)?;
        let query = CompiledQuery::new(&mln, &[spec.name])?;
        Ok(LearnedMln {
            name: spec.name,
            mln,
            query,
        })
    }

    /// P(target atom) for each grounding, as (arguments, probability).
    fn marginals(&self, evidence: &Database) -> Vec<(Vec<String>, f64)> {
        self.query
            .marginals(evidence)
            .map(|m| m.into_iter().map(|(atom, p)| (atom.args, p)).collect())
            .unwrap_or_default()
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
}

impl PiModel {
    /// `started(name)` is told as each option kind's search begins.
    pub fn learn(
        form: PiForm,
        examples: &[PiExample],
        opts: &StructureOptions,
        started: &mut dyn FnMut(&'static str),
    ) -> Result<PiModel, MlnError> {
        if form == PiForm::Gesture {
            started(GESTURE_KIND.name);
            let train = examples
                .iter()
                .map(|e| {
                    let Instruction::Point(x) = point_at(&e.state, e.action) else {
                        unreachable!("point_at points")
                    };
                    with_target(&e.state, Some(("Point", vec![e.state.thing_name(x)])))
                })
                .collect::<Result<Vec<_>, _>>()?;
            let kinds = vec![LearnedMln::learn(&GESTURE_KIND, &train, opts)?];
            return Ok(PiModel { form, kinds });
        }
        let kinds = PI_KINDS
            .iter()
            .map(|spec| {
                started(spec.name);
                let train = examples
                    .iter()
                    .map(|e| {
                        let atom = action_atom(&e.state, e.action);
                        with_target(&e.state, (atom.0 == spec.name).then_some(atom))
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                LearnedMln::learn(spec, &train, opts)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PiModel { form, kinds })
    }

    pub fn distribution(&self, state: &State) -> Vec<(Action, f64)> {
        state_database(state)
            .map(|evidence| self.distribution_given(state, &evidence))
            .unwrap_or_default()
    }

    /// As `distribution`, with the state's evidence already built.
    pub fn distribution_given(&self, state: &State, evidence: &Database) -> Vec<(Action, f64)> {
        let admissible = state.admissible();
        let mut scores: Vec<(Action, f64)> = admissible.iter().map(|a| (a, 0.0)).collect();
        for kind in &self.kinds {
            for (args, p) in kind.marginals(evidence) {
                let action = match (kind.name, args.first()) {
                    ("Point", Some(thing)) => state
                        .thing_named(thing)
                        .and_then(|x| pi_reading(state, Instruction::Point(x))),
                    ("Pickup", _) => Some(Action::Pickup),
                    ("Drop", _) => Some(Action::Drop),
                    (_, Some(thing)) => state.thing_named(thing).map(Action::Goto),
                    _ => None,
                };
                let Some(action) = action else { continue };
                // GotoObject scores objects only, GotoBasket baskets only
                let fits = match action {
                    Action::Goto(t) if kind.name != "Point" => {
                        (kind.name == "GotoObject") == state.is_object(t)
                    }
                    _ => true,
                };
                if let Some(slot) = scores
                    .iter_mut()
                    .find(|(a, _)| *a == action)
                    .filter(|_| fits)
                {
                    slot.1 = p;
                }
            }
        }
        normalise(scores)
    }
}

/// The Phi model's binding MLN: P(Attend(x) | state).
#[derive(Clone, Debug)]
pub struct PhiBinding {
    pub model: LearnedMln,
}

impl PhiBinding {
    pub fn learn(examples: &[PhiExample], opts: &StructureOptions) -> Result<PhiBinding, MlnError> {
        let train = examples
            .iter()
            .map(|e| {
                with_target(
                    &e.state,
                    Some(("Attend", vec![e.state.thing_name(e.binding)])),
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(PhiBinding {
            model: LearnedMln::learn(&PHI_KIND, &train, opts)?,
        })
    }

    /// (thing, probability) for every thing of the state.
    pub fn binding(&self, state: &State) -> Vec<(crate::domain::Thing, f64)> {
        state_database(state)
            .map(|evidence| self.binding_given(state, &evidence))
            .unwrap_or_default()
    }

    /// As `binding`, with the state's evidence already built.
    pub fn binding_given(
        &self,
        state: &State,
        evidence: &Database,
    ) -> Vec<(crate::domain::Thing, f64)> {
        self.model
            .marginals(evidence)
            .into_iter()
            .filter_map(|(args, p)| Some((state.thing_named(args.first()?)?, p)))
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
    /// The Phi model's P(Attend(x)) for every thing x.
    pub binding: Vec<(crate::domain::Thing, f64)>,
}

impl Models {
    /// Both models' outputs at `state`, from one translation of the state into evidence.
    pub fn outputs(&self, state: &State) -> ModelOutputs {
        let Ok(evidence) = state_database(state) else {
            return ModelOutputs::default();
        };
        ModelOutputs {
            pi: self.pi.distribution_given(state, &evidence),
            binding: self.phi.binding_given(state, &evidence),
        }
    }

    /// Model name -> (weight, formula), each by decreasing |weight| (the paper's Table 1).
    pub fn formulas(&self) -> Vec<(String, Vec<(f64, String)>)> {
        self.all()
            .map(|k| (k.name.to_string(), k.formulas()))
            .collect()
    }

    /// Every model in Alchemy syntax, formulas by decreasing |weight| (hard ones first),
    /// for `--print-models`.
    pub fn to_alchemy(&self) -> String {
        self.all()
            .map(|k| format!("// ---- {} ----\n{}\n", k.name, k.to_alchemy()))
            .collect()
    }

    /// The pi model's MLNs, then the Phi model's.
    fn all(&self) -> impl Iterator<Item = &LearnedMln> {
        self.pi.kinds.iter().chain(std::iter::once(&self.phi.model))
    }
}

/// Everything model learning needs, owned, so that it can move to a worker thread.
#[derive(Clone, Debug)]
pub struct LearningJob {
    pub form: PiForm,
    pub data: TrainingData,
    pub structure: StructureOptions,
}

impl LearningJob {
    pub fn run(&self, progress: &mut dyn FnMut(&str, f64)) -> Result<Models, MlnError> {
        learn_models(self.form, &self.data, &self.structure, progress)
    }
}

/// Learns both models; `progress(stage, fraction)` is told as each MLN is done.
pub fn learn_models(
    form: PiForm,
    data: &TrainingData,
    opts: &StructureOptions,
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
    let pi = PiModel::learn(form, &data.pi, opts, &mut |name| {
        progress(name, done / total);
        done += 1.0;
    })?;
    progress("Attend", (total - 1.0) / total);
    let phi = PhiBinding::learn(&data.phi, opts)?;
    progress("done", 1.0);
    Ok(Models { pi, phi })
}
