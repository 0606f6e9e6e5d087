//! Outcome tests of "Sort by colour even when taught badly": fixed seeds, bounds that fail
//! on a regression (wrong drops, return), never timings.

use sorter::agent::{AgentKind, Phase, Session, SessionConfig};
use sorter::domain::{Action, Layout, REWARD_WRONG_DROP, StartMode};
use sorter::experiment::run;
use sorter::instruct::{Instruction, TeacherKind, Verdict, oracle_action, point_at};

fn config(start: StartMode, seed: u64, teacher: TeacherKind) -> SessionConfig {
    let mut c = SessionConfig::new(Layout::classic(), AgentKind::If, start, seed);
    c.teacher = teacher;
    c
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = xs.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn experiment_one_seed_six_no_longer_locks_into_wrong_drops() {
    // landed main: from the second block on, 2 wrong drops of 3 in every episode
    let s = run(
        config(StartMode::Blocks(200), 6, TeacherKind::Oracle),
        1000,
        &mut |_, _| {},
    )
    .unwrap();
    let test: Vec<_> = s
        .history()
        .iter()
        .filter(|r| r.phase == Phase::Test)
        .collect();
    for block in 0..5 {
        let last50 = &test[block * 200 + 150..block * 200 + 200];
        let wrong = mean(last50.iter().map(|r| r.wrong_drops as f64));
        assert!(
            wrong <= 0.05,
            "block {block}: {wrong} wrong drops per episode"
        );
    }
    let last100 = &test[900..];
    let ret = mean(last100.iter().map(|r| r.ret));
    let best = mean(last100.iter().map(|r| r.optimal_return));
    assert!(ret >= 0.97 * best, "return {ret} of {best}");
}

/// Teaches six episodes from one start as the oracle would, except that in the first
/// episode the teacher carries the object to a basket of another colour and drops it there.
fn taught_with_one_wrong_drop(seed: u64) -> Session {
    let mut config = config(StartMode::Fixed, seed, TeacherKind::Human);
    config.train_episodes = 6;
    let layout = config.layout.clone();
    let mut s = Session::new(config);
    let mut erred = false;
    while s.phase() == Phase::Train {
        let state = *s.state();
        let wrong_basket = state.carrying().and_then(|o| {
            state
                .baskets()
                .find(|b| state.colour(*b) != state.colour(o))
        });
        let gesture = match wrong_basket {
            // point at the wrong basket, and again once there: a Drop into it
            Some(b) if !erred => {
                if state.robot_at() == b {
                    erred = true;
                }
                Instruction::Point(b)
            }
            _ => point_at(&state, oracle_action(&state, &layout)),
        };
        s.instruct(gesture).unwrap();
    }
    assert!(erred, "seed {seed}: the start state offers no wrong basket");
    assert_eq!(s.earned_sizes().1, 1, "the wrong drop is marked penalised");
    assert_eq!(s.history()[0].wrong_drops, 1);
    s
}

#[test]
fn one_wrong_drop_in_the_teaching_is_not_repeated() {
    for seed in [1, 2, 3] {
        let mut s = taught_with_one_wrong_drop(seed);
        s.learn_models(&mut |_, _| {}).unwrap();
        let taught_wrong = s
            .training_data()
            .pi
            .iter()
            .find(|e| e.verdict == Verdict::Penalised)
            .unwrap()
            .state;
        // (episode, the state before) of every wrong drop after the training
        let mut wrong = Vec::new();
        for _ in 0..100 {
            if s.needs_model_learning() {
                s.learn_models(&mut |_, _| {}).unwrap();
            }
            let episode = s.episode();
            s.run_episode_observed(&mut |r| {
                if r.outcome.reward == REWARD_WRONG_DROP {
                    wrong.push((episode, r.before));
                }
            });
        }
        assert!(
            wrong.iter().all(|(_, b)| b.key() != taught_wrong.key()),
            "seed {seed}: the taught wrong drop was repeated"
        );
        // measured: seed 1 makes one other wrong drop in its first episode alone (episode
        // 6), learns from that penalty too, and never again; seeds 2 and 3 make none
        assert!(
            wrong.iter().all(|(e, _)| *e == 6) && wrong.len() <= 1,
            "seed {seed}: wrong drops after training {wrong:?}"
        );
        // where the teacher dropped wrongly the pi model, which learned from the penalised
        // example, proposes something else; the critic learned from one penalty among
        // the taught drops rates the drop below even odds (measured 0.30-0.38), not yet
        // low enough to veto it (VETO_BELOW)
        let out = s.models().unwrap().outputs(&taught_wrong);
        let critic = out
            .critic
            .iter()
            .find(|(a, _)| *a == Action::Drop)
            .unwrap()
            .1;
        assert!(critic < 0.5, "seed {seed}: P(right) of the drop {critic}");
        let top = out.pi.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert_ne!(top.0, Action::Drop, "seed {seed}: {:?}", out.pi);
        // and the last episode is within two steps of the optimal return
        let last = s.history().last().unwrap();
        assert!(
            last.ret >= last.optimal_return - 2.0,
            "seed {seed}: {last:?}"
        );
    }
}

/// A 1000-episode run taught by a teacher wrong three times in ten: every episode, and
/// the last 100's wrong drops per episode, mean return and mean optimal return.
fn noisy_run(seed: u64) -> (Vec<sorter::agent::EpisodeRow>, f64, f64, f64) {
    let s = run(
        config(StartMode::Random, seed, TeacherKind::Noisy(0.3)),
        1000,
        &mut |_, _| {},
    )
    .unwrap();
    let h = s.history().to_vec();
    let last100 = &h[h.len() - 100..];
    let wrong = mean(last100.iter().map(|r| r.wrong_drops as f64));
    let ret = mean(last100.iter().map(|r| r.ret));
    let best = mean(last100.iter().map(|r| r.optimal_return));
    (h, wrong, ret, best)
}

#[test]
fn a_teacher_wrong_three_times_in_ten_ends_with_few_wrong_drops() {
    for seed in [1, 3] {
        let (_, wrong, ret, best) = noisy_run(seed);
        assert!(
            wrong <= 0.02,
            "seed {seed}: {wrong} wrong drops per episode"
        );
        assert!(ret >= 0.97 * best, "seed {seed}: return {ret} of {best}");
    }
}

/// Seeds 2 and 4 learn a Phi model that, carrying an object, sends the robot from one
/// wrong basket to the other and back (it walked 200-step episodes to the end 126 times
/// in seed 2's run). Coming back to a state strikes out the option taken there before.
#[test]
fn a_model_that_walks_in_cycles_is_overruled_by_the_episode_s_memory() {
    for seed in [2, 4] {
        let (h, _, ret, best) = noisy_run(seed);
        assert_eq!(
            h.iter().filter(|r| r.truncated).count(),
            0,
            "seed {seed}: episodes cut at the step limit"
        );
        assert!(ret >= 0.97 * best, "seed {seed}: return {ret} of {best}");
    }
}

#[test]
fn the_paper_s_set_up_learns_once_from_the_teacher() {
    let mut c = config(StartMode::Random, 1, TeacherKind::Noisy(0.3));
    c.learn_from_rewards = false;
    c.confidence = sorter::agent::ConfidenceKind::Margin;
    let s = run(c, 50, &mut |_, _| {}).unwrap();
    assert_eq!(s.learnings(), 1);
    assert_eq!(s.earned_sizes().0, 0);
}

/// The clean oracle never stands at a wrong basket, so its demonstrations cannot show that
/// a Drop there is wrong; a teacher who errs does, and the penalties teach the critics.
#[test]
fn penalised_drops_teach_the_critics_the_colour_rule() {
    let base = config(StartMode::Random, 1, TeacherKind::Noisy(0.3));
    let end_models = run(base.clone(), 1000, &mut |_, _| {}).unwrap();
    let probes = sorter::experiment::probe_states(&base.layout, sorter::experiment::PROBE_STATES);
    let end = sorter::experiment::score(end_models.models().unwrap(), &probes);
    assert!(end.drops_at_right >= 0.95, "{end:?}");
    assert_eq!(end.holds_at_wrong_with_critics, 1.0, "{end:?}");
}

/// Wrong drops over all 1000 episodes after a clean oracle's six taught episodes, and the
/// run's history.
fn oracle_run(seed: u64) -> (u32, Vec<sorter::agent::EpisodeRow>) {
    let s = run(
        config(StartMode::Random, seed, TeacherKind::Oracle),
        1000,
        &mut |_, _| {},
    )
    .unwrap();
    let h = s.history().to_vec();
    let wrong = h
        .iter()
        .filter(|r| r.phase == Phase::Test)
        .map(|r| r.wrong_drops)
        .sum();
    (wrong, h)
}

/// Seed 52 dropped wrongly 4 times in 1000 episodes (seeds 53 and 54 once each) while
/// Phi valued Goto(B2) at the projection onto the attended B3, where B2's colour is not
/// seen: Phi now judges each option where it is the attended thing's.
#[test]
fn a_clean_oracle_leaves_no_trickle_of_wrong_drops() {
    for seed in [52, 53, 54] {
        let (wrong, h) = oracle_run(seed);
        let episodes = h.iter().filter(|r| r.phase == Phase::Test).count();
        assert!(
            f64::from(wrong) <= 0.002 * episodes as f64,
            "seed {seed}: {wrong} wrong drops in {episodes} episodes"
        );
    }
}

/// The first 50 episodes alone after a teacher wrong three times in ten: seeds 1, 11 and
/// 13 were at 91.5%, 94.6% and 92.4% of the optimal return with 5, 3 and 3 wrong drops
/// while Phi judged every option at every projection.
#[test]
fn a_noisy_teacher_s_first_fifty_episodes_are_near_the_optimum() {
    for seed in [1, 11, 13] {
        let s = run(
            config(StartMode::Random, seed, TeacherKind::Noisy(0.3)),
            50,
            &mut |_, _| {},
        )
        .unwrap();
        let first50: Vec<_> = (s.history().iter())
            .filter(|r| r.phase == Phase::Test)
            .collect();
        assert_eq!(first50.len(), 50);
        let ret: f64 = first50.iter().map(|r| r.ret).sum();
        let best: f64 = first50.iter().map(|r| r.optimal_return).sum();
        let wrong: u32 = first50.iter().map(|r| r.wrong_drops).sum();
        assert!(ret >= 0.98 * best, "seed {seed}: return {ret} of {best}");
        assert!(
            wrong <= 1,
            "seed {seed}: {wrong} wrong drops in 50 episodes"
        );
    }
}
