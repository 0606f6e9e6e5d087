//! The session file's shape: plain serde structs, readable in TOML, and what reading one
//! may find wrong ([`Invalid`]). The session owns its saved form: `resume` converts both
//! ways and `save` only reads and writes the text. Numbers that do not fit TOML's 64-bit
//! signed integers (seeds, random-stream positions, packed state keys, fingerprints) are
//! written as text; options and things by their names.

use crate::agent::EpisodeRow;
use crate::mln::StructureOptions;
use crate::rl::QConfig;
use serde::{Deserialize, Serialize};

/// The session file format this sorter writes: 2, whose history and Q-tables are compact
/// lines (`compact.rs`). It reads format 1 too (the same file with those as tables).
pub const FORMAT_VERSION: u32 = 2;

/// A part of a session file that does not fit the rest: the key it sits at (a dotted path
/// with array indices, `history[3].frac_pi`) and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct Invalid {
    pub key: String,
    pub message: String,
}

impl Invalid {
    pub fn new(key: &str, message: impl Into<String>) -> Invalid {
        Invalid {
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// The number `s` reads as, or what was expected there (`what`) at `key`.
pub fn number<T: std::str::FromStr>(s: &str, key: &str, what: &str) -> Result<T, Invalid> {
    s.parse()
        .map_err(|_| Invalid::new(key, format!("expected {what}, found `{s}`")))
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SessionFile {
    pub format_version: u32,
    /// The room, as a layout file.
    pub layout: String,
    pub config: ConfigFile,
    /// Where each random stream of the seed stands (ChaCha8 word positions).
    pub streams: StreamsFile,
    pub progress: ProgressFile,
    /// The room's state now (the current episode's).
    pub room: StateFile,
    pub block: BlockFile,
    pub episode_so_far: TallyFile,
    pub decisions: StatsFile,
    pub q: QFile,
    pub phi_q: QFile,
    pub data: DataFile,
    pub models: Option<ModelsFile>,
    /// Format 1's history, a table per finished episode (format 2 leaves it empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub history: Vec<EpisodeRow>,
    /// Format 2's history, a line per finished episode (`compact::history_line`), in a
    /// table of its own so that the tables before it stay at the file's top.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<EpisodesFile>,
    /// The models learned before `models`, oldest first: what replay explains the earlier
    /// episodes' decisions with.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub earlier_models: Vec<ModelsFile>,
    /// The finished episodes' traces (a save from before replays has none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replays: Vec<ReplayFile>,
    /// The trace of the episode in progress, from its start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_so_far: Option<ReplayFile>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EpisodesFile {
    pub lines: Vec<String>,
}

impl SessionFile {
    /// Format 2's history lines (none in format 1), from `bulk` if they were read there.
    pub fn episode_lines<'a>(&'a self, bulk: &Bulk<'a>) -> Lines<'a> {
        bulk.episode_lines
            .unwrap_or_else(|| Lines::Parsed(self.episodes.as_ref().map_or(&[], |e| &e.lines)))
    }
}

/// A list of strings of a session file, one entry to a line: the strings the TOML reader
/// gave, or the lines of the file's text itself. `save` reads the bulky lists (a Q-table
/// of a million states, a history of 100,000 episodes) straight from the text, so that a
/// load holds neither a TOML tree of them nor a string per entry beside the text.
#[derive(Clone, Copy, Debug)]
pub enum Lines<'a> {
    Parsed(&'a [String]),
    /// `len` lines of the form `    "ENTRY",` (the last one's comma may be left out), each
    /// entry with no quote, backslash or control character in it, so that it is the
    /// string TOML reads there.
    Text {
        body: &'a str,
        len: usize,
    },
}

impl<'a> Lines<'a> {
    pub fn len(&self) -> usize {
        match self {
            Lines::Parsed(l) => l.len(),
            Lines::Text { len, .. } => *len,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Each entry's string, in order.
    pub fn iter(&self) -> impl Iterator<Item = &'a str> + 'a {
        let (parsed, text): (&[String], &str) = match *self {
            Lines::Parsed(l) => (l, ""),
            Lines::Text { body, .. } => (&[], body),
        };
        parsed
            .iter()
            .map(String::as_str)
            .chain(text.lines().map(|l| {
                let l = l.trim();
                let l = l.strip_suffix(',').unwrap_or(l);
                l.strip_prefix('"')
                    .and_then(|l| l.strip_suffix('"'))
                    .unwrap_or(l)
            }))
    }
}

/// The bulky lists of a session file that were read straight from its text ([`Lines`]);
/// the file's own fields for them are then left empty. None: read by the TOML reader.
#[derive(Clone, Debug, Default)]
pub struct Bulk<'a> {
    /// `q.table`.
    pub q_table: Option<Lines<'a>>,
    /// `phi_q.table`.
    pub phi_q_table: Option<Lines<'a>>,
    /// `episodes.lines`.
    pub episode_lines: Option<Lines<'a>>,
    /// `replays[k].steps`, by `k`.
    pub replay_steps: Vec<Option<Lines<'a>>>,
    /// `replay_so_far.steps`.
    pub replay_so_far_steps: Option<Lines<'a>>,
}

/// One of the bulky lists of a session file, which a save writes entry by entry
/// (`Session::bulk_lines`) rather than holding them all as strings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BulkList {
    QTable,
    PhiQTable,
    EpisodeLines,
    /// `replays[k].steps`.
    ReplaySteps(usize),
    ReplaySoFarSteps,
}

impl<'a> Bulk<'a> {
    /// The steps of `replays[k]` (`k` None: `replay_so_far`), from here if they were read
    /// here, else as the TOML reader gave them in `f`.
    pub fn steps(&self, k: Option<usize>, f: &'a ReplayFile) -> Lines<'a> {
        let here = match k {
            Some(k) => self.replay_steps.get(k).copied().flatten(),
            None => self.replay_so_far_steps,
        };
        here.unwrap_or(Lines::Parsed(&f.steps))
    }
}

/// One episode's trace: its start and one line per step (`agent::session` trace format:
/// `chooser option tau` then `key=value` fields; see the README, "Replay").
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReplayFile {
    pub episode: u32,
    pub start: StateFile,
    pub steps: Vec<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    pub agent: String,
    pub start: String,
    pub seed: String,
    pub train_episodes: u32,
    pub teacher: String,
    pub confidence: String,
    pub q_temperature: f64,
    pub pi_form: String,
    pub learn_from_rewards: bool,
    pub q: QConfig,
    pub structure: StructureOptions,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StreamsFile {
    pub env: String,
    pub start: String,
    pub agent: String,
    pub teacher: String,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProgressFile {
    /// Episodes finished.
    pub episode: u32,
    /// Episodes before this one are taught.
    pub train_until: u32,
    /// The phase the current episode began in.
    pub phase: String,
    pub steps_in_episode: u32,
    pub optimal_steps: u32,
    pub optimal_return: f64,
    pub data_version: String,
    pub models_version: String,
    pub unlearned_bonuses: u32,
    pub learnings: u32,
    /// The episodes below this one had their replays dropped to keep the session's memory
    /// bound (none: 0, and the key is left out).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub replays_dropped: u32,
    /// The first rows of the history were episodes in the room the session was taught in
    /// (`sorter run --train-layout`), checked against no room (none: 0, left out).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub earlier_rows: u32,
    /// The teacher's Phi reading in force ("" for none).
    pub binding: String,
    pub pending_phi: Option<PendingFile>,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PendingFile {
    pub key: String,
    pub action: String,
    pub reward: f64,
    pub tau: f64,
}

/// A state: colours (objects, then baskets), position indices, the basket each object was
/// dropped into ("" for none), where the robot is and what it carries ("" for nothing).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StateFile {
    pub colours: Vec<String>,
    pub positions: Vec<u32>,
    pub dropped_in: Vec<String>,
    pub robot: String,
    pub carrying: String,
}

/// Experiment 1's schedule: the block's start state and the next never-seen colour.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BlockFile {
    pub current: Option<StateFile>,
    pub next_fresh_colour: u32,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TallyFile {
    pub steps: u32,
    pub ret: f64,
    pub wrong_drops: u32,
    pub duration: f64,
    /// Options chosen by pi, Phi and Q (or the teacher).
    pub chosen_by: [u32; 3],
    /// The options already taken from each state this episode.
    pub taken: Vec<TakenFile>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TakenFile {
    pub key: String,
    pub actions: Vec<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StatsFile {
    pub decisions: String,
    pub ties: String,
    pub wins: [String; 3],
    pub tie_wins: [String; 3],
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct QFile {
    pub epsilon: f64,
    /// Format 1: one row per state met, sorted by key, so that the file does not depend on
    /// a hash map's order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rows: Vec<QRowFile>,
    /// Format 2: the same rows as lines (`compact::q_file`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub table: Vec<String>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct QRowFile {
    pub key: String,
    /// Q of every option index (Pickup, Drop, Goto(thing 1), ...).
    pub q: Vec<f64>,
    pub visits: Vec<u32>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DataFile {
    pub pi: Vec<PiExampleFile>,
    pub phi: Vec<PhiExampleFile>,
    pub earned: Vec<PiExampleFile>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PiExampleFile {
    pub state: StateFile,
    pub action: String,
    /// shown, rewarded or penalised.
    pub verdict: String,
    pub taught: bool,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhiExampleFile {
    pub state: StateFile,
    pub binding: String,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModelsFile {
    pub pi_form: String,
    pub pi: Vec<MlnFile>,
    pub critics: Vec<MlnFile>,
    pub phi: MlnFile,
}

/// A learned MLN in Alchemy syntax, with the fingerprint of the examples it came from.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MlnFile {
    pub name: String,
    pub trained_on: String,
    pub mln: String,
}
