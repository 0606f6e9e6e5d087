//! Teachers behind one interface: a human (the app feeds the gestures), the paper's oracle,
//! and a noisy oracle.

use super::instruction::{Instruction, pi_reading, point_at};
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
}

impl std::str::FromStr for TeacherKind {
    type Err = String;
    fn from_str(s: &str) -> Result<TeacherKind, String> {
        match s {
            "human" => Ok(TeacherKind::Human),
            "oracle" => Ok(TeacherKind::Oracle),
            _ => match s.strip_prefix("noisy:").map(str::parse::<f64>) {
                Some(Ok(p)) if (0.0..=1.0).contains(&p) => Ok(TeacherKind::Noisy(p)),
                _ => Err(format!(
                    "expected human, oracle or noisy:P with 0 <= P <= 1, found `{s}`"
                )),
            },
        }
    }
}

impl std::fmt::Display for TeacherKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TeacherKind::Human => f.write_str("human"),
            TeacherKind::Oracle => f.write_str("oracle"),
            TeacherKind::Noisy(p) => write!(f, "noisy:{p}"),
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

    /// Whether this teacher instructs by itself.
    pub fn is_automatic(&self) -> bool {
        self.kind != TeacherKind::Human
    }

    /// The gesture at `state`, or None for the human (who gestures through the app).
    pub fn instruct(&mut self, state: &State, layout: &Layout) -> Option<Instruction> {
        let best = oracle_action(state, layout);
        match self.kind {
            TeacherKind::Human => None,
            TeacherKind::Oracle => Some(point_at(state, best)),
            TeacherKind::Noisy(p) => {
                if self.rng.random::<f64>() >= p {
                    return Some(point_at(state, best));
                }
                let right = point_at(state, best);
                let wrong: Vec<Instruction> = state
                    .things()
                    .map(Instruction::Point)
                    .filter(|i| *i != right && pi_reading(state, *i).is_some())
                    .collect();
                if wrong.is_empty() {
                    return Some(right);
                }
                Some(wrong[self.rng.random_range(0..wrong.len())])
            }
        }
    }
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
    use crate::domain::{Env, StartSampler, optimal_steps};
    use rand::SeedableRng;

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
                .contains("human, oracle or noisy:P")
        );
        assert_eq!(
            Teacher::new(TeacherKind::Human, ChaCha8Rng::seed_from_u64(0)).instruct(
                &StartSampler::new(&Layout::classic()).draw(&mut ChaCha8Rng::seed_from_u64(0)),
                &Layout::classic()
            ),
            None
        );
    }
}
