//! The figures of an experiment's report: which are drawn (return and episode length of
//! its arms, split where one chart would hold too many lines; fig4's shares) and the
//! chart each one is, for `svg` to draw.

use super::report::{
    Measure, OPTIMAL_RETURN, OPTIMAL_STEPS, RETURN, SHARES, STEPS, label, per_episode, runs_of,
    total_inputs,
};
use super::series::{SMOOTHING, smoothed_curve, window_mean, windows};
use super::stats::mean_ci;
use super::suite::{Arm, BLOCKS, Experiment, Run, Settings};
use super::svg::{Band, Chart};
use super::svg_points::{Point, PointsChart, Series};
use crate::agent::AgentKind;
use crate::domain::StartMode;

/// One figure: its file, title, measure and the arms drawn.
pub(super) struct Figure {
    pub(super) file: String,
    title: String,
    y_label: &'static str,
    arms: Vec<Arm>,
    /// Draw the model shares of the first arm instead of one curve per arm.
    shares: bool,
    measure: Measure,
    optimum: Option<Measure>,
}

/// The figures of `experiment`: return and episode length of its arms (split where one
/// figure would hold too many), fig4's model shares.
pub(super) fn figures_of(experiment: Experiment, settings: &Settings) -> Vec<Figure> {
    let arms = settings.arms(experiment);
    let groups: Vec<(&str, Vec<Arm>)> = match experiment {
        Experiment::Noise => ["noisy", "pointing"]
            .iter()
            .map(|kind| {
                let keep = |a: &&Arm| {
                    let t = a.teaching.teacher.to_string();
                    a.agent == AgentKind::Q || t == "oracle" || t.starts_with(kind)
                };
                (*kind, arms.iter().filter(keep).copied().collect())
            })
            .collect(),
        Experiment::Confidence => ["exp1", "exp2"]
            .iter()
            .map(|e| {
                let blocks = *e == "exp1";
                let of = |a: &&Arm| matches!(a.teaching.start, StartMode::Blocks(_)) == blocks;
                (*e, arms.iter().filter(of).copied().collect())
            })
            .collect(),
        _ => vec![("", arms.clone())],
    };
    let mut out = vec![];
    for (group, arms) in groups {
        let suffix = if group.is_empty() {
            String::new()
        } else {
            format!("-{group}")
        };
        let of = if group.is_empty() {
            String::new()
        } else {
            format!(", {group}")
        };
        for (stem, what, y_label, measure, optimum) in [
            ("return", "Return", "return", RETURN, OPTIMAL_RETURN),
            ("steps", "Episode length", "steps", STEPS, OPTIMAL_STEPS),
        ] {
            out.push(Figure {
                file: format!("{stem}{suffix}.svg"),
                title: format!("{experiment}{of}: {what}"),
                y_label,
                arms: arms.clone(),
                shares: false,
                measure,
                optimum: Some(optimum),
            });
        }
    }
    if experiment == Experiment::Fig4 {
        out.push(Figure {
            file: "shares.svg".into(),
            title: "fig4: IF's decisions taken by each model".into(),
            y_label: "share of decisions",
            arms: arms.clone(),
            shares: true,
            measure: STEPS,
            optimum: None,
        });
    }
    out
}

/// The chart of one figure.
pub(super) fn chart(
    experiment: Experiment,
    settings: &Settings,
    figure: &Figure,
    runs: &[Run],
) -> Chart {
    let band = |name: String, values: &[Vec<f64>]| {
        let c = smoothed_curve(values, SMOOTHING);
        Band {
            name,
            mean: c.mean,
            lo: c.lo,
            hi: c.hi,
        }
    };
    let bands: Vec<Band> = if figure.shares {
        let of_arm = runs_of(runs, &figure.arms[0]);
        SHARES
            .iter()
            .map(|(name, f)| band(name.to_string(), &per_episode(&of_arm, *f)))
            .collect()
    } else {
        figure
            .arms
            .iter()
            .map(|a| {
                band(
                    label(experiment, a),
                    &per_episode(&runs_of(runs, a), figure.measure),
                )
            })
            .collect()
    };
    let optimum = figure.optimum.and_then(|f| {
        let first = figure.arms.first()?;
        let values = per_episode(&runs_of(runs, first), f);
        Some((
            "optimal".to_string(),
            smoothed_curve(&values, SMOOTHING).mean,
        ))
    });
    let marks = match (experiment, settings.blocks()) {
        (Experiment::Exp1, StartMode::Blocks(n)) => (1..BLOCKS)
            .map(|b| (b * n + 1, "colour change".to_string()))
            .collect(),
        _ => vec![],
    };
    Chart {
        title: figure.title.clone(),
        x_label: format!(
            "episode after training (mean over seeds of a {SMOOTHING}-episode moving average, 95% band)"
        ),
        y_label: figure.y_label.into(),
        first_episode: 1,
        bands,
        optimum,
        marks,
    }
}

/// The ask experiment's figure of effort: the return of the first window alone against
/// the teacher's inputs (gestures and questions, mean over seeds), a series per question
/// budget through its teachings (3, 6 and 12 episodes), each point with the 95% interval
/// of its return; the optimum of that window dashed.
pub(super) fn effort_chart(settings: &Settings, arms: &[Arm], runs: &[Run]) -> PointsChart {
    let first = windows(settings.episodes as usize)[0];
    let mut budgets: Vec<u32> = arms.iter().map(|a| a.ask_budget).collect();
    budgets.sort_unstable();
    budgets.dedup();
    let series = (budgets.iter())
        .map(|&q| {
            let mut points: Vec<Point> = (arms.iter())
                .filter(|a| a.ask_budget == q)
                .map(|a| {
                    let of_arm = runs_of(runs, a);
                    let inputs: Vec<f64> = of_arm.iter().map(|r| total_inputs(r)).collect();
                    let (y, h) = window_mean(&per_episode(&of_arm, RETURN), first);
                    Point {
                        x: mean_ci(&inputs).0,
                        y,
                        lo: y - h,
                        hi: y + h,
                    }
                })
                .collect();
            points.sort_by(|a, b| a.x.total_cmp(&b.x));
            Series {
                name: format!("{q} question{}", if q == 1 { "" } else { "s" }),
                points,
            }
        })
        .collect();
    let optimum = arms
        .first()
        .map(|a| window_mean(&per_episode(&runs_of(runs, a), OPTIMAL_RETURN), first).0);
    PointsChart {
        title: format!("ask: return in episodes {}-{} alone", first.0, first.1),
        x_label:
            "teacher's inputs (gestures + questions; mean over seeds, 95% interval of the return)"
                .into(),
        y_label: "return".into(),
        series,
        reference: optimum.map(|o| ("optimal".to_string(), o)),
    }
}
