//! Teachers behind one interface: a human (the app feeds the gestures), the paper's oracle,
//! a noisy oracle (a wrong thing at random) and a near-miss pointer (a neighbouring thing).

use super::instruction::{Instruction, phi_reading, pi_reading, point_at};
use crate::domain::{Action, Layout, State, Thing};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TeacherKind {
    /// Gestures come from the keyboard; the teacher never instructs by itself.
    Human,
    /// Always gestures, optimally in steps.
    Oracle,
    /// The oracle, but with probability p it points at a uniformly random wrong target.
    Noisy(f64),
    /// The oracle, but with probability p the gesture lands on the thing nearest to the
    /// intended one (a depth camera's or a hurried hand's near miss).
    Pointing(f64),
}

/// The teachers a user can name, in the order help texts and errors list them: the name as
/// typed (P a probability), whether it teaches by itself (a headless run needs one that
/// does), and a note for the app's help. A new teacher adds its line here, its arms to
/// `FromStr` and `Display` below, and its paragraph to the README.
const NAMES: [(&str, bool, &str); 4] = [
    ("human", false, "you, with the keys"),
    ("oracle", true, ""),
    ("noisy:P", true, ""),
    ("pointing:P", true, ""),
];

impl TeacherKind {
    /// The names of `NAMES` as a list in words, `human, oracle, noisy:P or pointing:P`: the
    /// automatic teachers only when `automatic`, each with its note when `notes`.
    pub fn listed(automatic: bool, notes: bool) -> String {
        let names: Vec<String> = (NAMES.iter())
            .filter(|(_, by_itself, _)| *by_itself || !automatic)
            .map(|(name, _, note)| {
                if notes && !note.is_empty() {
                    format!("{name} ({note})")
                } else {
                    name.to_string()
                }
            })
            .collect();
        match names.split_last() {
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        }
    }
}

impl std::str::FromStr for TeacherKind {
    type Err = crate::named::NameError;
    fn from_str(s: &str) -> Result<TeacherKind, crate::named::NameError> {
        match s {
            "human" => Ok(TeacherKind::Human),
            "oracle" => Ok(TeacherKind::Oracle),
            _ => rate(s, "noisy:")
                .map(TeacherKind::Noisy)
                .or_else(|| rate(s, "pointing:").map(TeacherKind::Pointing))
                .ok_or_else(|| {
                    let names = TeacherKind::listed(false, false);
                    crate::named::NameError::new(format!("{names} with 0 <= P <= 1"), s)
                }),
        }
    }
}

/// The P of `PREFIX:P` when it is a probability (NaN is not).
fn rate(s: &str, prefix: &str) -> Option<f64> {
    let p: f64 = s.strip_prefix(prefix)?.parse().ok()?;
    (0.0..=1.0).contains(&p).then_some(p)
}

/// The name `FromStr` reads back (the save files store the teacher so).
impl std::fmt::Display for TeacherKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TeacherKind::Human => f.write_str("human"),
            TeacherKind::Oracle => f.write_str("oracle"),
            TeacherKind::Noisy(p) => write!(f, "noisy:{p}"),
            TeacherKind::Pointing(p) => write!(f, "pointing:{p}"),
        }
    }
}

#[derive(Clone)]
pub struct Teacher {
    kind: TeacherKind,
    rng: ChaCha8Rng,
}

impl Teacher {
    pub fn new(kind: TeacherKind, rng: ChaCha8Rng) -> Teacher {
        Teacher { kind, rng }
    }

    pub fn kind(&self) -> TeacherKind {
        self.kind
    }

    pub(crate) fn rng(&self) -> &ChaCha8Rng {
        &self.rng
    }

    /// The gesture at `state`, or None for the human (who gestures through the app).
    /// Every gesture given has an admissible pi reading (`Session::step` relies on it).
    pub fn instruct(&mut self, state: &State, layout: &Layout) -> Option<Instruction> {
        if self.kind == TeacherKind::Human {
            return None;
        }
        let right = point_at(state, oracle_action(state, layout));
        let kind = self.kind;
        let instead = match kind {
            TeacherKind::Noisy(p) if self.slips(p) => self.pick(&wrong_things(state, right)),
            TeacherKind::Pointing(p) if self.slips(p) => {
                let target = phi_reading(right).expect("the oracle points");
                self.pick(&near_misses(state, layout, target))
            }
            _ => None,
        };
        Some(instead.map_or(right, Instruction::Point))
    }

    /// Whether this gesture goes wrong, with probability `p` (one draw, always).
    fn slips(&mut self, p: f64) -> bool {
        self.rng.random::<f64>() < p
    }

    /// One of `among`, uniformly (one draw whenever there is a choice to make, even of
    /// one: the noisy teacher's stream has always been drawn so).
    fn pick(&mut self, among: &[Thing]) -> Option<Thing> {
        if among.is_empty() {
            return None;
        }
        Some(among[self.rng.random_range(0..among.len())])
    }
}

/// The things other than the one `right` points at whose gesture is admissible: the noisy
/// teacher's wrong targets.
fn wrong_things(state: &State, right: Instruction) -> Vec<Thing> {
    state
        .things()
        .filter(|t| Instruction::Point(*t) != right && admissible(state, *t))
        .collect()
}

fn admissible(state: &State, t: Thing) -> bool {
    pi_reading(state, Instruction::Point(t)).is_some()
}

/// Where a near miss of a gesture at `target` lands: among the other things whose gesture
/// is admissible, those whose positions are nearest (Euclidean, in the layout's
/// coordinates) to `target`'s, in thing order; several when tied exactly, none when no
/// other gesture is admissible. An inadmissible nearer thing is passed over, since an
/// automatic teacher gestures admissibly.
pub fn near_misses(state: &State, layout: &Layout, target: Thing) -> Vec<Thing> {
    let at = state.position(target);
    let others: Vec<(f64, Thing)> = state
        .things()
        .filter(|t| *t != target && admissible(state, *t))
        .map(|t| (layout.distance(at, state.position(t)), t))
        .collect();
    let Some(nearest) = others.iter().map(|o| o.0).min_by(f64::total_cmp) else {
        return Vec::new();
    };
    others
        .into_iter()
        .filter(|o| o.0 == nearest)
        .map(|o| o.1)
        .collect()
}

/// The oracle's option: go to the nearest unsorted object, pick it up, go to the nearest
/// basket of its colour, drop. Ties in distance go to the lower-numbered thing.
pub fn oracle_action(state: &State, layout: &Layout) -> Action {
    let here = state.position(state.robot_at());
    let nearest = |candidates: &mut dyn Iterator<Item = Thing>| {
        candidates
            .map(|t| (layout.distance(here, state.position(t)), t))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
            .map(|(_, t)| t)
    };
    match state.carrying() {
        Some(o) => {
            let at = state.robot_at();
            if state.is_basket(at) && state.colour(at) == state.colour(o) {
                Action::Drop
            } else {
                let target = nearest(
                    &mut state
                        .baskets()
                        .filter(|b| state.colour(*b) == state.colour(o)),
                )
                .expect("start states are solvable");
                Action::Goto(target)
            }
        }
        None => {
            let at = state.robot_at();
            if state.is_object(at) && !state.in_basket(at) {
                Action::Pickup
            } else {
                let target = nearest(&mut state.objects().filter(|o| !state.in_basket(*o)))
                    .expect("oracle asked in a finished episode");
                Action::Goto(target)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Colour, Env, StartSampler, apply, optimal_steps};
    use rand::SeedableRng;
    use rand::seq::IndexedRandom;

    #[test]
    fn oracle_is_optimal_in_steps() {
        let layout = Layout::classic();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut teacher = Teacher::new(TeacherKind::Oracle, ChaCha8Rng::seed_from_u64(6));
        let mut from_object = 0;
        for seed in 0..300 {
            let start = StartSampler::new(&layout).draw(&mut rng);
            let mut env = Env::new(layout.clone(), seed);
            env.start(start);
            let mut ret = 0.0;
            loop {
                let i = teacher.instruct(env.state(), &layout).unwrap();
                let a = pi_reading(env.state(), i).expect("the oracle's gestures are admissible");
                let out = env.step(a).unwrap();
                ret += out.reward;
                if out.done {
                    break;
                }
            }
            assert_eq!(env.steps(), optimal_steps(&start), "{start}");
            assert_eq!(ret, 3.0 * 50.0 - (env.steps() - 3) as f64);
            assert_eq!(ret, crate::domain::optimal_return(&start));
            if start.is_object(start.robot_at()) {
                assert_eq!(env.steps(), 11);
                from_object += 1;
            }
        }
        assert!(from_object > 100);
    }

    #[test]
    fn noisy_teacher_errs_at_the_rate_asked_and_only_admissibly() {
        let layout = Layout::classic();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut teacher = Teacher::new(TeacherKind::Noisy(0.3), ChaCha8Rng::seed_from_u64(2));
        let (mut wrong, mut total) = (0, 0);
        for _ in 0..2000 {
            let s = StartSampler::new(&layout).draw(&mut rng);
            let i = teacher.instruct(&s, &layout).unwrap();
            assert!(pi_reading(&s, i).is_some());
            total += 1;
            wrong += u32::from(pi_reading(&s, i) != Some(oracle_action(&s, &layout)));
        }
        let rate = wrong as f64 / total as f64;
        assert!((rate - 0.3).abs() < 0.03, "{rate}");
    }

    #[test]
    fn every_listed_teacher_parses_and_the_automatic_ones_teach_by_themselves() {
        assert_eq!(
            TeacherKind::listed(false, true),
            "human (you, with the keys), oracle, noisy:P or pointing:P"
        );
        assert_eq!(
            TeacherKind::listed(true, false),
            "oracle, noisy:P or pointing:P"
        );
        for (name, by_itself, _) in NAMES {
            let kind: TeacherKind = name.replace('P', "0.5").parse().unwrap();
            assert_eq!(kind != TeacherKind::Human, by_itself, "{name}");
        }
    }

    #[test]
    fn teacher_kinds_parse() {
        assert_eq!(
            "noisy:0.25".parse::<TeacherKind>(),
            Ok(TeacherKind::Noisy(0.25))
        );
        assert!("noisy:2".parse::<TeacherKind>().is_err());
        assert!(
            "robot"
                .parse::<TeacherKind>()
                .unwrap_err()
                .to_string()
                .contains("human, oracle, noisy:P or pointing:P")
        );
        assert_eq!(
            Teacher::new(TeacherKind::Human, ChaCha8Rng::seed_from_u64(0)).instruct(
                &StartSampler::new(&Layout::classic()).draw(&mut ChaCha8Rng::seed_from_u64(0)),
                &Layout::classic()
            ),
            None
        );
    }

    /// The classic room's colours matched by index: O1, B1 red; O2, B2 green; O3, B3 blue.
    fn classic_state(positions: &[u8], robot_at: u8) -> State {
        let c = [0, 1, 2, 0, 1, 2].map(Colour);
        State::new(3, 3, &c, positions, Thing(robot_at))
    }

    /// The gesture of a teacher of `kind` (seeded `seed`) at `state` in the classic room.
    fn gesture(kind: TeacherKind, seed: u64, state: &State) -> Instruction {
        let mut t = Teacher::new(kind, ChaCha8Rng::seed_from_u64(seed));
        t.instruct(state, &Layout::classic()).unwrap()
    }

    /// States that random admissible walks from random starts pass through (unfinished
    /// ones, so the oracle has a gesture), in `layout`.
    fn visited(layout: &Layout, seed: u64, n: usize) -> Vec<State> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::with_capacity(n);
        let mut s = StartSampler::new(layout).draw(&mut rng);
        while out.len() < n {
            if s.is_done() {
                s = StartSampler::new(layout).draw(&mut rng);
                continue;
            }
            out.push(s);
            let options: Vec<Action> = s.admissible().iter().collect();
            s = apply(&s, *options.choose(&mut rng).unwrap()).0;
        }
        out
    }

    #[test]
    fn near_miss_is_the_nearest_other_thing_in_the_classic_room() {
        // things on their own positions: O1..O3 at P1..P3 (y = 0), B1..B3 at P4..P6 (y = 4);
        // the robot empty-handed at B1 (P4) is sent to O1 (P1, distance 4)
        let layout = Layout::classic();
        let s = classic_state(&[0, 1, 2, 3, 4, 5], 3);
        assert_eq!(oracle_action(&s, &layout), Action::Goto(Thing(0)));
        // O2 (P2) and B1 (P4) are both 4 from P1, but B1 is where the robot stands and a
        // Pickup at a basket is not admissible: O2 it is
        assert_eq!(near_misses(&s, &layout, Thing(0)), vec![Thing(1)]);
        assert_eq!(layout.distance(0, 1), 4.0);
        for t in [2, 4, 5] {
            assert!(layout.distance(0, t) > 4.0, "P{} is farther", t + 1);
        }
        let i = gesture(TeacherKind::Pointing(1.0), 3, &s);
        assert_eq!(i, Instruction::Point(Thing(1)));
        assert_eq!(pi_reading(&s, i), Some(Action::Goto(Thing(1))));
        assert_eq!(phi_reading(i), Some(Thing(1)));
    }

    #[test]
    fn near_miss_passes_over_nearer_things_whose_gesture_is_not_admissible() {
        // B1 (red) at P1, O1 (red) at P2, O2 at P4, O3 at P3, B2 at P5, B3 at P6
        let layout = Layout::classic();
        let mut s = classic_state(&[1, 3, 2, 0, 4, 5], 1);
        // sort O2 into B2, then pick up O1: the oracle now sends the robot to B1 (P1)
        for a in [
            Action::Pickup,
            Action::Goto(Thing(4)),
            Action::Drop,
            Action::Goto(Thing(0)),
            Action::Pickup,
        ] {
            s = apply(&s, a).0;
        }
        assert_eq!(oracle_action(&s, &layout), Action::Goto(Thing(3)));
        // nearest to P1: O1 at P2 (the robot's place, where Drop is not admissible) and O2
        // at P4 (sorted), both 4 away; next B2 at P5, sqrt(32) away, admissible
        assert_eq!(pi_reading(&s, Instruction::Point(Thing(0))), None);
        assert_eq!(pi_reading(&s, Instruction::Point(Thing(1))), None);
        assert_eq!(near_misses(&s, &layout, Thing(3)), vec![Thing(4)]);
        assert_eq!(layout.distance(0, 4), 32f64.sqrt());
        let i = gesture(TeacherKind::Pointing(1.0), 9, &s);
        assert_eq!(pi_reading(&s, i), Some(Action::Goto(Thing(4))));
    }

    #[test]
    fn near_miss_ties_are_drawn_from_the_teachers_rng() {
        // the robot at O1 (P1) is to pick it up: O2 (P2) and B1 (P4) are both 4 away
        let layout = Layout::classic();
        let s = classic_state(&[0, 1, 2, 3, 4, 5], 0);
        assert_eq!(oracle_action(&s, &layout), Action::Pickup);
        assert_eq!(near_misses(&s, &layout, Thing(0)), vec![Thing(1), Thing(3)]);
        let draws = |seed| {
            let mut t = Teacher::new(TeacherKind::Pointing(1.0), ChaCha8Rng::seed_from_u64(seed));
            (0..200)
                .map(|_| phi_reading(t.instruct(&s, &layout).unwrap()).unwrap())
                .collect::<Vec<_>>()
        };
        let a = draws(4);
        assert_eq!(a, draws(4), "the same seed draws the same");
        assert_ne!(a, draws(5));
        let o2 = a.iter().filter(|t| **t == Thing(1)).count();
        assert!(a.iter().all(|t| [Thing(1), Thing(3)].contains(t)));
        assert!((70..130).contains(&o2), "{o2} of 200 at O2");
    }

    #[test]
    fn pointing_never_missing_is_the_oracle() {
        for (i, s) in visited(&Layout::classic(), 11, 2000).iter().enumerate() {
            let oracle = gesture(TeacherKind::Oracle, i as u64, s);
            assert_eq!(
                gesture(TeacherKind::Pointing(0.0), i as u64, s),
                oracle,
                "{s}"
            );
        }
    }

    #[test]
    fn pointing_always_missing_never_gives_the_intended_gesture_when_it_can_miss() {
        let layout = Layout::classic();
        let mut t = Teacher::new(TeacherKind::Pointing(1.0), ChaCha8Rng::seed_from_u64(2));
        let mut missed = 0;
        for s in visited(&layout, 12, 2000) {
            let right = point_at(&s, oracle_action(&s, &layout));
            let near = near_misses(&s, &layout, phi_reading(right).unwrap());
            let i = t.instruct(&s, &layout).unwrap();
            if near.is_empty() {
                assert_eq!(i, right, "{s}");
            } else {
                assert!(near.contains(&phi_reading(i).unwrap()), "{s}");
                missed += 1;
            }
        }
        assert!(missed > 1900, "{missed}");
    }

    #[test]
    fn pointing_gestures_are_admissible_and_miss_at_the_rate_asked() {
        let large = Layout::load(std::path::Path::new("layouts/large.toml")).unwrap();
        for (seed, layout) in [(21, Layout::classic()), (22, large)] {
            let mut t = Teacher::new(TeacherKind::Pointing(0.3), ChaCha8Rng::seed_from_u64(seed));
            let states = visited(&layout, seed, 3000);
            let mut missed = 0;
            for s in &states {
                let i = t.instruct(s, &layout).unwrap();
                assert!(pi_reading(s, i).is_some(), "{i:?} in {s}");
                missed += u32::from(i != point_at(s, oracle_action(s, &layout)));
            }
            // a miss is impossible only where no other gesture is admissible: rare
            let rate = f64::from(missed) / states.len() as f64;
            assert!((0.26..0.33).contains(&rate), "{} {rate}", layout.name);
        }
    }

    #[test]
    fn pointing_teachers_parse_and_print_as_the_saves_read_them() {
        for kind in [
            TeacherKind::Pointing(0.3),
            TeacherKind::Pointing(0.0),
            TeacherKind::Pointing(1.0),
            TeacherKind::Noisy(0.125),
        ] {
            assert_eq!(kind.to_string().parse::<TeacherKind>(), Ok(kind));
        }
        assert_eq!(TeacherKind::Pointing(0.3).to_string(), "pointing:0.3");
        for bad in [
            "pointing:1.5",
            "pointing:-0.1",
            "pointing:",
            "pointing:NaN",
            "pointing",
        ] {
            let e = bad.parse::<TeacherKind>().unwrap_err().to_string();
            assert!(
                e.contains("pointing:P with 0 <= P <= 1") && !e.contains('\n'),
                "{e}"
            );
        }
    }
}
