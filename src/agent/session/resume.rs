//! A session to and from its saved form (`file::SessionFile`): everything needed to go on
//! exactly where it stopped. The models' output cache is left out: it is a pure function of
//! the models and is refilled as states are met.

use super::compact;
use super::file::*;
use super::trace_file::{replays_of, trace_file};
use super::*;
use crate::domain::Colour;
use crate::instruct::{LearnedMln, PhiBinding, PiModel};

fn text<T: fmt::Display>(x: T) -> String {
    x.to_string()
}

fn word_pos(rng: &ChaCha8Rng) -> String {
    rng.get_word_pos().to_string()
}

fn resumed_stream(seed: u64, which: u64, pos: &str, key: &str) -> Result<ChaCha8Rng, Invalid> {
    let mut rng = stream(seed, which);
    rng.set_word_pos(number(pos, key, "a random stream's word position")?);
    Ok(rng)
}

pub(super) fn state_file(s: &State) -> StateFile {
    let name = |t: Option<Thing>| t.map_or(String::new(), |t| s.thing_name(t));
    StateFile {
        colours: s.colours().iter().map(|c| c.name()).collect(),
        positions: s.things().map(|t| s.position(t) as u32).collect(),
        dropped_in: s.objects().map(|o| name(s.dropped_in(o))).collect(),
        robot: s.thing_name(s.robot_at()),
        carrying: name(s.carrying()),
    }
}

/// A state of `layout`'s room, every field checked.
pub(super) fn state_of(f: &StateFile, layout: &Layout, key: &str) -> Result<State, Invalid> {
    let (n_obj, n_bas) = (layout.objects, layout.baskets);
    entries_agree(f, layout, key)?;
    let colours = colours_of(&f.colours, key)?;
    let positions = positions_of(&f.positions, layout, key)?;
    let probe = State::new(n_obj, n_bas, &colours, &positions, Thing(0));
    let thing = |name: &str, field: &str| {
        probe.thing_named(name).ok_or_else(|| {
            Invalid::new(
                &format!("{key}.{field}"),
                format!(
                    "expected a thing of the room (O1..O{n_obj}, B1..B{n_bas}), found `{name}`"
                ),
            )
        })
    };
    let mut state = State::new(
        n_obj,
        n_bas,
        &colours,
        &positions,
        thing(&f.robot, "robot")?,
    );
    for (i, b) in f.dropped_in.iter().enumerate() {
        if b.is_empty() {
            continue;
        }
        let basket = thing(b, "dropped_in")?;
        if !state.is_basket(basket) {
            return Err(Invalid::new(
                &format!("{key}.dropped_in"),
                format!("expected a basket, found the object `{b}`"),
            ));
        }
        state.dropped_in[i] = Some(basket);
    }
    if !f.carrying.is_empty() {
        let o = thing(&f.carrying, "carrying")?;
        if !state.is_object(o) || state.in_basket(o) {
            return Err(Invalid::new(
                &format!("{key}.carrying"),
                format!("expected an object not yet sorted, found `{}`", f.carrying),
            ));
        }
        state.carrying = Some(o);
    }
    Ok(state)
}

/// The state's lists have an entry per thing (per object for `dropped_in`) of the layout.
fn entries_agree(f: &StateFile, layout: &Layout, key: &str) -> Result<(), Invalid> {
    let (n_obj, n) = (layout.objects, layout.objects + layout.baskets);
    for (field, len, want, of) in [
        ("colours", f.colours.len(), n, "thing"),
        ("positions", f.positions.len(), n, "thing"),
        ("dropped_in", f.dropped_in.len(), n_obj, "object"),
    ] {
        if len != want {
            return Err(Invalid::new(
                &format!("{key}.{field}"),
                format!("expected {want} entries (one per {of} of the layout), found {len}"),
            ));
        }
    }
    Ok(())
}

fn colours_of(names: &[String], key: &str) -> Result<Vec<Colour>, Invalid> {
    names
        .iter()
        .map(|c| {
            Colour::from_name(c).ok_or_else(|| {
                Invalid::new(
                    &format!("{key}.colours"),
                    format!("expected a colour name, found `{c}`"),
                )
            })
        })
        .collect()
}

fn positions_of(indices: &[u32], layout: &Layout, key: &str) -> Result<Vec<u8>, Invalid> {
    indices
        .iter()
        .map(|&p| {
            (p as usize)
                .lt(&layout.positions.len())
                .then_some(p as u8)
                .ok_or_else(|| {
                    Invalid::new(
                        &format!("{key}.positions"),
                        format!(
                            "expected a position index below {}, found {p}",
                            layout.positions.len()
                        ),
                    )
                })
        })
        .collect()
}

fn action_of(name: &str, state: &State, key: &str) -> Result<Action, Invalid> {
    let goto = name
        .strip_prefix("Goto(")
        .and_then(|r| r.strip_suffix(')'))
        .and_then(|t| state.thing_named(t));
    match (name, goto) {
        ("Pickup", _) => Ok(Action::Pickup),
        ("Drop", _) => Ok(Action::Drop),
        (_, Some(t)) => Ok(Action::Goto(t)),
        _ => Err(Invalid::new(
            key,
            format!("expected Pickup, Drop or Goto(a thing of the room), found `{name}`"),
        )),
    }
}

fn verdict_name(v: Verdict) -> &'static str {
    match v {
        Verdict::Shown => "shown",
        Verdict::Rewarded => "rewarded",
        Verdict::Penalised => "penalised",
    }
}

fn verdict_of(s: &str, key: &str) -> Result<Verdict, Invalid> {
    match s {
        "shown" => Ok(Verdict::Shown),
        "rewarded" => Ok(Verdict::Rewarded),
        "penalised" => Ok(Verdict::Penalised),
        _ => Err(Invalid::new(
            key,
            format!("expected shown, rewarded or penalised, found `{s}`"),
        )),
    }
}

fn phase_of(s: &str, key: &str) -> Result<Phase, Invalid> {
    match s {
        "train" => Ok(Phase::Train),
        "test" => Ok(Phase::Test),
        _ => Err(Invalid::new(
            key,
            format!("expected train or test, found `{s}`"),
        )),
    }
}

fn parsed<T: std::str::FromStr>(s: &str, key: &str) -> Result<T, Invalid>
where
    T::Err: fmt::Display,
{
    s.parse()
        .map_err(|e: T::Err| Invalid::new(key, e.to_string()))
}

fn probability(x: f64, key: &str) -> Result<f64, Invalid> {
    if (0.0..=1.0).contains(&x) {
        Ok(x)
    } else {
        Err(Invalid::new(
            key,
            format!("expected a probability between 0 and 1, found {x}"),
        ))
    }
}

fn mln_file(m: &LearnedMln) -> MlnFile {
    MlnFile {
        name: m.name.to_string(),
        trained_on: text(m.trained_on()),
        mln: m.mln.to_alchemy(),
    }
}

fn mln_of(f: &MlnFile, critic: bool, key: &str) -> Result<LearnedMln, Invalid> {
    let trained_on = number(&f.trained_on, &format!("{key}.trained_on"), "a fingerprint")?;
    LearnedMln::resume(&f.name, &f.mln, &format!("{key}.mln"), trained_on, critic)
        .map_err(|e| Invalid::new(&format!("{key}.mln"), e.to_string()))
}

fn pi_example_file(e: &PiExample) -> PiExampleFile {
    PiExampleFile {
        state: state_file(&e.state),
        action: e.action.describe(&e.state),
        verdict: verdict_name(e.verdict).into(),
        taught: e.taught,
    }
}

fn pi_example_of(f: &PiExampleFile, layout: &Layout, key: &str) -> Result<PiExample, Invalid> {
    let state = state_of(&f.state, layout, &format!("{key}.state"))?;
    Ok(PiExample {
        action: action_of(&f.action, &state, &format!("{key}.action"))?,
        verdict: verdict_of(&f.verdict, &format!("{key}.verdict"))?,
        taught: f.taught,
        state,
    })
}

fn pi_examples(es: &[PiExample]) -> Vec<PiExampleFile> {
    es.iter().map(pi_example_file).collect()
}

fn pi_examples_of(
    fs: &[PiExampleFile],
    layout: &Layout,
    key: &str,
) -> Result<Vec<PiExample>, Invalid> {
    each_of(fs, key, |_, f, at| pi_example_of(f, layout, at))
}

/// Each entry `i` of a list, read by `of` with its key `key[i]` (for the errors).
pub(super) fn each_of<F, T>(
    fs: &[F],
    key: &str,
    of: impl Fn(usize, &F, &str) -> Result<T, Invalid>,
) -> Result<Vec<T>, Invalid> {
    fs.iter()
        .enumerate()
        .map(|(i, f)| of(i, f, &format!("{key}[{i}]")))
        .collect()
}

fn count_text(xs: [u64; 3]) -> [String; 3] {
    xs.map(text)
}

fn counts_of(xs: &[String; 3], key: &str) -> Result<[u64; 3], Invalid> {
    let mut out = [0; 3];
    for (o, x) in out.iter_mut().zip(xs) {
        *o = number(x, key, "a count")?;
    }
    Ok(out)
}

impl Session {
    /// Everything needed to go on exactly where this session stands.
    pub fn to_file(&self) -> SessionFile {
        self.file_with(true)
    }

    /// The session's file with its bulky lists (`BulkList`) left empty, for a save that
    /// writes them entry by entry with `bulk_lines`; the history's table is kept when it
    /// has rows, so that its list has its place.
    pub fn to_file_without_bulk(&self) -> SessionFile {
        self.file_with(false)
    }

    /// The session's file, its bulky lists written out or (`bulk` false) left empty.
    fn file_with(&self, bulk: bool) -> SessionFile {
        let (block, next_fresh) = self.schedule.position();
        let q_file = |q: &QLearner| {
            if bulk {
                compact::q_file(q)
            } else {
                QFile {
                    epsilon: q.epsilon(),
                    rows: Vec::new(),
                    table: Vec::new(),
                }
            }
        };
        let trace_file = |t: &EpisodeTrace| {
            if bulk {
                trace_file(t)
            } else {
                ReplayFile {
                    episode: t.episode,
                    start: state_file(&t.start),
                    steps: Vec::new(),
                }
            }
        };
        SessionFile {
            format_version: FORMAT_VERSION,
            layout: self.config.layout.to_toml(),
            config: config_file(&self.config),
            streams: StreamsFile {
                env: word_pos(self.env.rng()),
                start: word_pos(&self.start_rng),
                agent: word_pos(&self.agent_rng),
                teacher: word_pos(self.teacher.rng()),
            },
            progress: self.progress_file(),
            room: state_file(self.env.state()),
            block: BlockFile {
                current: block.as_ref().map(state_file),
                next_fresh_colour: u32::from(next_fresh),
            },
            episode_so_far: tally_file(&self.tally),
            decisions: StatsFile {
                decisions: text(self.stats.decisions),
                ties: text(self.stats.ties),
                wins: count_text(self.stats.wins),
                tie_wins: count_text(self.stats.tie_wins),
            },
            q: q_file(&self.q),
            phi_q: q_file(&self.phi_q),
            data: data_file(&self.data),
            models: self.models.as_ref().map(models_file),
            history: Vec::new(),
            episodes: (!self.history.is_empty()).then(|| EpisodesFile {
                lines: if bulk {
                    self.history.iter().map(compact::history_line).collect()
                } else {
                    Vec::new()
                },
            }),
            earlier_models: self.earlier_models.iter().map(|m| models_file(m)).collect(),
            replays: self.traces.iter().map(&trace_file).collect(),
            replay_so_far: self.trace.as_ref().map(&trace_file),
        }
    }

    /// Where the session stands in its episodes and in its learning.
    fn progress_file(&self) -> ProgressFile {
        ProgressFile {
            episode: self.episode,
            train_until: self.train_until,
            phase: self.episode_phase.to_string(),
            steps_in_episode: self.env.steps(),
            optimal_steps: self.optimal,
            optimal_return: self.optimal_return,
            data_version: text(self.data_version),
            models_version: text(self.models_version),
            unlearned_bonuses: self.unlearned_bonuses,
            learnings: self.learnings,
            replays_dropped: self.replays_dropped,
            earlier_rows: self.earlier_rows,
            binding: self
                .binding
                .map_or(String::new(), |t| self.env.state().thing_name(t)),
            pending_phi: self.pending_phi.map(|p| PendingFile {
                key: text(p.key),
                action: text(p.action.index()),
                reward: p.reward,
                tau: p.tau,
            }),
        }
    }

    /// The session a file describes, every part checked against the others; `layout` is
    /// the file's room, already read.
    pub fn from_file(f: &SessionFile, layout: Layout) -> Result<Session, Invalid> {
        Session::from_parts(f, &Bulk::default(), layout)
    }

    /// The session a file describes whose bulky lists `bulk` were read straight from its
    /// text (`save::from_toml`), as `from_file`.
    pub fn from_parts(
        f: &SessionFile,
        bulk: &Bulk<'_>,
        layout: Layout,
    ) -> Result<Session, Invalid> {
        super::checks::counts_agree(f, bulk)?;
        let config = config_of(&f.config, &layout)?;
        let seed = config.seed;
        let p = &f.progress;
        let room = state_of(&f.room, &layout, "room")?;
        let episode = super::after_training(p.episode, p.train_until);
        let schedule = schedule_of(&f.block, &layout, config.start, episode)?;
        let binding = binding_of(&p.binding, &room)?;
        let earlier_models = f
            .earlier_models
            .iter()
            .enumerate()
            .map(|(k, m)| models_of(m, &format!("earlier_models[{k}]")).map(Arc::new))
            .collect::<Result<Vec<_>, _>>()?;
        let versions = (earlier_models.len() + usize::from(f.models.is_some())) as u32;
        let (traces, trace) = replays_of(f, bulk, &layout, versions, room)?;
        let traces = VecDeque::from(traces);
        let history = super::checks::rows_of(f, bulk, &layout, seed, &traces)?;
        let trace_bytes = traces.iter().map(EpisodeTrace::heap_bytes).sum();
        let st = &f.streams;
        let mut session = Session {
            env: Env::resume(
                layout.clone(),
                room,
                p.steps_in_episode,
                resumed_stream(seed, STREAM_ENV, &st.env, "streams.env")?,
            ),
            schedule,
            start_rng: resumed_stream(seed, STREAM_START, &st.start, "streams.start")?,
            agent_rng: resumed_stream(seed, STREAM_AGENT, &st.agent, "streams.agent")?,
            teacher: Teacher::new(
                config.teacher,
                resumed_stream(seed, STREAM_TEACHER, &st.teacher, "streams.teacher")?,
            ),
            q: compact::q_of(
                &f.q,
                bulk.q_table.unwrap_or(Lines::Parsed(&f.q.table)),
                f.format_version,
                config.q,
                &layout,
                "q",
                config.max_q_memory,
            )?,
            phi_q: compact::q_of(
                &f.phi_q,
                bulk.phi_q_table.unwrap_or(Lines::Parsed(&f.phi_q.table)),
                f.format_version,
                config.q,
                &layout,
                "phi_q",
                config.max_q_memory,
            )?,
            data: data_of(&f.data, &layout)?,
            models: f
                .models
                .as_ref()
                .map(|m| models_of(m, "models"))
                .transpose()?,
            earlier_models,
            data_version: number(&p.data_version, "progress.data_version", "a count")?,
            models_version: number(&p.models_version, "progress.models_version", "a count")?,
            unlearned_bonuses: p.unlearned_bonuses,
            learnings: p.learnings,
            outputs: FxHashMap::default(),
            binding,
            pending_phi: p
                .pending_phi
                .as_ref()
                .map(|x| pending_of(x, &layout))
                .transpose()?,
            train_until: p.train_until,
            episode: p.episode,
            episode_phase: phase_of(&p.phase, "progress.phase")?,
            optimal: p.optimal_steps,
            optimal_return: p.optimal_return,
            tally: tally_of(&f.episode_so_far, &layout)?,
            history,
            traces,
            trace_bytes,
            replays_dropped: p.replays_dropped,
            earlier_rows: p.earlier_rows,
            trace,
            stats: stats_of(&f.decisions)?,
            asking: super::ask::Asking::default(),
            config,
        };
        session.keep_within_bound();
        Ok(session)
    }
}

/// The start schedule where the file left it: Experiment 1's block and its next
/// never-seen colour; `episode` is the episode since training ended (None during it).
fn schedule_of(
    b: &BlockFile,
    layout: &Layout,
    mode: StartMode,
    episode: Option<u32>,
) -> Result<StartSchedule, Invalid> {
    let current = b
        .current
        .as_ref()
        .map(|s| state_of(s, layout, "block.current"))
        .transpose()?;
    let next_fresh = u8::try_from(b.next_fresh_colour).map_err(|_| {
        Invalid::new(
            "block.next_fresh_colour",
            "expected a colour index below 256",
        )
    })?;
    Ok(StartSchedule::resume(mode, current, next_fresh, episode))
}

fn config_file(c: &SessionConfig) -> ConfigFile {
    ConfigFile {
        agent: text(c.agent),
        start: text(c.start),
        seed: text(c.seed),
        train_episodes: c.train_episodes,
        teacher: text(c.teacher),
        confidence: text(c.confidence),
        q_temperature: c.q_temperature,
        pi_form: c.pi_form.to_string(),
        learn_from_rewards: c.learn_from_rewards,
        q: c.q,
        structure: c.structure.clone(),
    }
}

/// The episode so far; the actions taken in each state in key order, so that the same
/// session writes the same file.
fn tally_file(t: &Tally) -> TallyFile {
    let mut taken: Vec<_> = t.taken.iter().collect();
    taken.sort_by_key(|(k, _)| **k);
    TallyFile {
        steps: t.steps,
        ret: t.ret,
        wrong_drops: t.wrong_drops,
        duration: t.duration,
        chosen_by: t.by,
        taken: taken
            .into_iter()
            .map(|(k, set)| TakenFile {
                key: text(*k),
                actions: set.iter().map(|a| text(a.index())).collect(),
            })
            .collect(),
    }
}

fn data_file(d: &TrainingData) -> DataFile {
    DataFile {
        pi: pi_examples(&d.pi),
        phi: d
            .phi
            .iter()
            .map(|e| PhiExampleFile {
                state: state_file(&e.state),
                binding: e.state.thing_name(e.binding),
            })
            .collect(),
        earned: pi_examples(&d.earned),
    }
}

/// The teacher's Phi reading in force: a thing of the room, or none ("").
fn binding_of(name: &str, room: &State) -> Result<Option<Thing>, Invalid> {
    if name.is_empty() {
        return Ok(None);
    }
    room.thing_named(name).map(Some).ok_or_else(|| {
        Invalid::new(
            "progress.binding",
            format!("expected a thing of the room, found `{name}`"),
        )
    })
}

fn stats_of(d: &StatsFile) -> Result<DecisionStats, Invalid> {
    Ok(DecisionStats {
        decisions: number(&d.decisions, "decisions.decisions", "a count")?,
        ties: number(&d.ties, "decisions.ties", "a count")?,
        wins: counts_of(&d.wins, "decisions.wins")?,
        tie_wins: counts_of(&d.tie_wins, "decisions.tie_wins")?,
    })
}

fn config_of(c: &ConfigFile, layout: &Layout) -> Result<SessionConfig, Invalid> {
    probability(c.q.epsilon, "config.q.epsilon")?;
    probability(c.q.epsilon_min, "config.q.epsilon_min")?;
    Ok(SessionConfig {
        layout: layout.clone(),
        agent: parsed(&c.agent, "config.agent")?,
        start: parsed(&c.start, "config.start")?,
        seed: number(&c.seed, "config.seed", "a seed (0 to 2^64-1)")?,
        q: c.q,
        train_episodes: c.train_episodes,
        teacher: parsed(&c.teacher, "config.teacher")?,
        confidence: parsed(&c.confidence, "config.confidence")?,
        q_temperature: c.q_temperature,
        structure: c.structure.clone(),
        pi_form: parsed(&c.pi_form, "config.pi_form")?,
        learn_from_rewards: c.learn_from_rewards,
        explain: false,
        replays: true,
        ask_budget: 0,
        max_memory: DEFAULT_MAX_MEMORY,
        max_q_memory: DEFAULT_MAX_Q_MEMORY,
    })
}

fn key_of(s: &str, key: &str) -> Result<u128, Invalid> {
    number(s, key, "a packed state key")
}

fn action_index(s: &str, layout: &Layout, key: &str) -> Result<Action, Invalid> {
    number::<usize>(s, key, "an option index")
        .ok()
        .filter(|&i| i < 2 + layout.n_things())
        .map(Action::from_index)
        .ok_or_else(|| Invalid::new(key, format!("expected an option of the room, found `{s}`")))
}

fn pending_of(x: &PendingFile, layout: &Layout) -> Result<PendingPhi, Invalid> {
    Ok(PendingPhi {
        key: key_of(&x.key, "progress.pending_phi.key")?,
        action: action_index(&x.action, layout, "progress.pending_phi.action")?,
        reward: x.reward,
        tau: x.tau,
    })
}

fn tally_of(t: &TallyFile, layout: &Layout) -> Result<Tally, Invalid> {
    let mut taken = FxHashMap::default();
    for (i, row) in t.taken.iter().enumerate() {
        let at = format!("episode_so_far.taken[{i}]");
        let mut set = ActionSet::default();
        for a in &row.actions {
            set.insert(action_index(a, layout, &format!("{at}.actions"))?);
        }
        taken.insert(key_of(&row.key, &format!("{at}.key"))?, set);
    }
    Ok(Tally {
        steps: t.steps,
        ret: t.ret,
        wrong_drops: t.wrong_drops,
        duration: t.duration,
        by: t.chosen_by,
        taken,
    })
}

fn data_of(d: &DataFile, layout: &Layout) -> Result<TrainingData, Invalid> {
    let phi = each_of(&d.phi, "data.phi", |_, e, at| {
        let state = state_of(&e.state, layout, &format!("{at}.state"))?;
        let binding = state.thing_named(&e.binding).ok_or_else(|| {
            Invalid::new(
                &format!("{at}.binding"),
                format!("expected a thing of the room, found `{}`", e.binding),
            )
        })?;
        Ok(PhiExample { state, binding })
    })?;
    Ok(TrainingData {
        pi: pi_examples_of(&d.pi, layout, "data.pi")?,
        phi,
        earned: pi_examples_of(&d.earned, layout, "data.earned")?,
    })
}

fn models_file(m: &Models) -> ModelsFile {
    ModelsFile {
        pi_form: m.pi.form.to_string(),
        pi: m.pi.kinds.iter().map(mln_file).collect(),
        critics: m.pi.critics.iter().map(mln_file).collect(),
        phi: mln_file(&m.phi.model),
    }
}

/// The models a file holds at `key` (`models`, or `earlier_models[k]` for the earlier
/// ones), each MLN checked at its own key.
fn models_of(m: &ModelsFile, key: &str) -> Result<Models, Invalid> {
    let many = |fs: &[MlnFile], critic: bool, key: &str| {
        each_of(fs, key, |_, x, at| mln_of(x, critic, at))
    };
    Ok(Models {
        pi: PiModel {
            form: parsed(&m.pi_form, &format!("{key}.pi_form"))?,
            kinds: many(&m.pi, false, &format!("{key}.pi"))?,
            critics: many(&m.critics, true, &format!("{key}.critics"))?,
        },
        phi: PhiBinding {
            model: mln_of(&m.phi, false, &format!("{key}.phi"))?,
        },
    })
}
