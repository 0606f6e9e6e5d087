//! The instruction models learned from the oracle's six episodes, judged on held-out states.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sorter::domain::{Action, Colour, Env, Layout, StartSampler, State};
use sorter::instruct::{
    PhiExample, PiExample, PiForm, Teacher, TeacherKind, TrainingData, Verdict, learn_models,
    oracle_action, phi_reading, pi_reading,
};
use sorter::mln::StructureOptions;

/// The oracle's six training episodes from random classic starts, both readings kept.
fn oracle_data(seed: u64, episodes: usize) -> TrainingData {
    let layout = Layout::classic();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut teacher = Teacher::new(TeacherKind::Oracle, ChaCha8Rng::seed_from_u64(seed + 1));
    let mut data = TrainingData::default();
    for e in 0..episodes {
        let mut env = Env::new(layout.clone(), e as u64);
        env.start(StartSampler::new(&layout).draw(&mut rng));
        while !env.state().is_done() {
            let s = *env.state();
            let i = teacher.instruct(&s, &layout).unwrap();
            let a = pi_reading(&s, i).unwrap();
            data.pi.push(PiExample {
                state: s,
                action: a,
                verdict: Verdict::Shown,
                taught: true,
            });
            if let Some(x) = phi_reading(i) {
                data.phi.push(PhiExample {
                    state: s,
                    binding: x,
                });
            }
            env.step(a).unwrap();
        }
    }
    data
}

/// Every state the oracle walks through from `n` fresh starts.
fn held_out(seed: u64, n: usize, recolour: Option<(Colour, Colour)>) -> Vec<State> {
    let layout = Layout::classic();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut states = Vec::new();
    for _ in 0..n {
        let mut s = StartSampler::new(&layout).draw(&mut rng);
        if let Some((from, to)) = recolour {
            s.recolour(from, to);
        }
        while !s.is_done() {
            states.push(s);
            s = sorter::domain::apply(&s, oracle_action(&s, &layout)).0;
        }
    }
    states
}

fn argmax(d: &[(Action, f64)]) -> Action {
    d.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap().0
}

#[test]
fn pi_model_follows_the_oracle_on_held_out_states_and_new_colours() {
    let data = oracle_data(11, 6);
    assert!(data.pi.len() >= 66 && data.phi.len() == data.pi.len());
    for form in [PiForm::PerOption, PiForm::Gesture] {
        check_form(form, &data);
    }
}

fn check_form(form: PiForm, data: &TrainingData) {
    let models = learn_models(form, data, &StructureOptions::default(), &mut |_, _| {}).unwrap();
    let layout = Layout::classic();
    for (label, recolour) in [
        ("seen colours", None),
        ("red became purple", Some((Colour(0), Colour(8)))),
    ] {
        let states = held_out(99, 40, recolour);
        let right = states
            .iter()
            .filter(|s| {
                let want = oracle_action(s, &layout);
                let got = argmax(&models.pi.distribution(s));
                // any nearest-equivalent choice counts: same kind of option, same colour
                got == want
                    || match (got, want) {
                        (Action::Goto(a), Action::Goto(b)) => {
                            s.is_object(a) == s.is_object(b)
                                && (s.is_object(a) || s.colour(a) == s.colour(b))
                        }
                        _ => false,
                    }
            })
            .count();
        let acc = right as f64 / states.len() as f64;
        eprintln!("{form:?} {label}: {right}/{} = {acc:.3}", states.len());
        assert!(acc >= 0.95, "{label}: accuracy {acc}");
    }
    eprintln!("{}", models.to_alchemy());
}
