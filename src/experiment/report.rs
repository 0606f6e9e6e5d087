//! What an experiment writes to `DIR/<experiment>/`: the long-format CSV of every episode,
//! the per-episode curves (raw and smoothed), and `summary.md`, which opens with the
//! command and settings and leads every table with return and wrong drops.

use super::csv::field;
use super::curve::settled_at;
use super::figures::{chart, effort_chart, figures_of};
use super::merge::parts_toml;
use super::rules::{RuleOutcome, colour_clauses_markdown, is_colour_rule, rules_markdown};
use super::series::{
    SMOOTHING, curve, smoothed_curve, stays_within, window_mean, windows, with_interval,
};
use super::stats::mean_ci;
use super::suite::{Arm, Experiment, Run, Settings};
use super::svg::{SvgError, svg};
use super::svg_points::points_svg;
use crate::agent::{AgentKind, EpisodeRow, Phase};
use crate::domain::StartMode;
use std::fmt::Write;

/// Wrong drops per episode a run must stay under to count as having unlearned them.
const SETTLED_BELOW: f64 = 0.05;
/// Episodes the settling of wrong drops is judged over.
const SETTLE_WINDOW: usize = 100;
/// How near the optimum the smoothed return must stay (a fraction of it).
const NEAR_OPTIMAL: f64 = 0.05;

/// The paper's name of an agent.
pub fn paper_name(agent: AgentKind) -> &'static str {
    match agent {
        AgentKind::Q => "SMDP Q",
        AgentKind::Pi => "Pi+Q",
        AgentKind::Phi => "Phi+Q",
        AgentKind::If => "IF",
    }
}

/// An arm's name in `experiment`'s tables and figures: the agent, and what this
/// experiment varies.
pub fn label(experiment: Experiment, arm: &Arm) -> String {
    let mut out = paper_name(arm.agent).to_string();
    if arm.agent == AgentKind::Q {
        return out;
    }
    match experiment {
        Experiment::Confidence => {
            let start = match arm.teaching.start {
                StartMode::Blocks(_) => "exp1",
                _ => "exp2",
            };
            let _ = write!(out, " {}, {start}", arm.confidence);
        }
        Experiment::Noise => {
            let _ = write!(out, " {}", arm.teaching.teacher);
        }
        Experiment::Demos => {
            let n = arm.teaching.episodes;
            let _ = write!(out, " {n} taught episode{}", if n == 1 { "" } else { "s" });
        }
        Experiment::Ask => {
            let (n, q) = (arm.teaching.episodes, arm.ask_budget);
            let _ = write!(
                out,
                " {n} taught episodes, {q} question{}",
                if q == 1 { "" } else { "s" }
            );
        }
        _ => {}
    }
    out
}

/// The text files every experiment's folder gets.
pub const FILES: [&str; 4] = [
    "summary.md",
    "runs.csv",
    "curves.csv",
    super::merge::PARTS_FILE,
];

/// Every file `experiment`'s folder gets: the text files, then its figures.
pub fn file_names(experiment: Experiment, settings: &Settings) -> Vec<String> {
    let mut names: Vec<String> = FILES.map(String::from).to_vec();
    names.extend(figures_of(experiment, settings).into_iter().map(|f| f.file));
    if experiment == Experiment::Ask {
        names.push(EFFORT_FILE.into());
    }
    names
}

/// The ask experiment's figure of the teacher's effort (`figures::effort_chart`).
pub const EFFORT_FILE: &str = "effort.svg";

/// One file of the report: its name in the experiment's folder and its text.
pub type ReportFile = (String, String);

/// The runs of `arm`, in seed order.
pub fn runs_of<'a>(runs: &'a [Run], arm: &Arm) -> Vec<&'a Run> {
    runs.iter().filter(|r| r.arm == *arm).collect()
}

/// The episodes after training of a run.
fn alone(run: &Run) -> impl Iterator<Item = &EpisodeRow> {
    run.history.iter().filter(|r| r.phase == Phase::Test)
}

/// A measure of every episode after training, per run.
pub fn per_episode(runs: &[&Run], f: Measure) -> Vec<Vec<f64>> {
    runs.iter().map(|r| alone(r).map(f).collect()).collect()
}

/// A measure of one episode.
pub type Measure = fn(&EpisodeRow) -> f64;

pub const STEPS: Measure = |r| f64::from(r.steps);
pub const RETURN: Measure = |r| r.ret;
pub const WRONG_DROPS: Measure = |r| f64::from(r.wrong_drops);
pub const OPTIMAL_STEPS: Measure = |r| f64::from(r.optimal_steps);
pub const OPTIMAL_RETURN: Measure = |r| r.optimal_return;
pub const SHARES: [(&str, Measure); 3] = [
    ("pi", |r| r.frac_pi),
    ("Phi", |r| r.frac_phi),
    ("Q", |r| r.frac_q),
];

/// The columns of `runs.csv`. `by_pi`, `by_phi` and `by_q` count the steps each model
/// chose, exactly, where the `frac_` columns round their shares.
pub const LONG_CSV_HEADER: &str = "seed,episode,agent,confidence,teacher,taught_episodes,layout,phase,steps,optimal_steps,return,optimal_return,wrong_drops,truncated,frac_pi,frac_phi,frac_q,duration,by_pi,by_phi,by_q\n";

/// The long-format CSV of every run of `arms`: one row per episode.
pub fn long_csv(experiment: Experiment, settings: &Settings, arms: &[Arm], runs: &[Run]) -> String {
    let mut out = String::from(LONG_CSV_HEADER);
    for arm in arms {
        let label = label(experiment, arm);
        let agent = field(&label);
        let room = |phase| match (phase, arm.transferred) {
            (Phase::Test, true) => &settings.transfer_layout.name,
            _ => &settings.base.layout.name,
        };
        for run in runs_of(runs, arm) {
            let mut counts = [0u32; 2];
            for r in &run.history {
                let n = &mut counts[usize::from(r.phase == Phase::Test)];
                *n += 1;
                let _ = writeln!(
                    out,
                    "{},{},{agent},{},{},{},{},{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{},{},{},{}",
                    run.seed,
                    n,
                    arm.confidence,
                    arm.teaching.teacher,
                    arm.teaching.episodes,
                    room(r.phase),
                    r.phase,
                    r.steps,
                    r.optimal_steps,
                    r.ret,
                    r.optimal_return,
                    r.wrong_drops,
                    r.truncated,
                    r.frac_pi,
                    r.frac_phi,
                    r.frac_q,
                    r.duration,
                    EpisodeRow::count(r.frac_pi, r.steps),
                    EpisodeRow::count(r.frac_phi, r.steps),
                    EpisodeRow::count(r.frac_q, r.steps)
                );
            }
        }
    }
    out
}

/// Every arm's per-episode curves: mean and 95% bounds, raw and smoothed.
pub fn curves_csv(experiment: Experiment, arms: &[Arm], runs: &[Run]) -> String {
    let mut out =
        String::from("agent,measure,episode,mean,lo,hi,smoothed_mean,smoothed_lo,smoothed_hi\n");
    let measures: Vec<(&str, Measure)> = [
        ("steps", STEPS),
        ("return", RETURN),
        ("wrong_drops", WRONG_DROPS),
        ("optimal_steps", OPTIMAL_STEPS),
        ("optimal_return", OPTIMAL_RETURN),
    ]
    .into_iter()
    // named as runs.csv names them
    .chain(
        ["frac_pi", "frac_phi", "frac_q"]
            .into_iter()
            .zip(SHARES.map(|(_, f)| f)),
    )
    .collect();
    for arm in arms {
        let label = label(experiment, arm);
        let name = field(&label);
        let of_arm = runs_of(runs, arm);
        for (measure, f) in &measures {
            let values = per_episode(&of_arm, *f);
            let (raw, smooth) = (curve(&values), smoothed_curve(&values, SMOOTHING));
            for e in 0..raw.mean.len() {
                let _ = writeln!(
                    out,
                    "{name},{measure},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
                    e + 1,
                    raw.mean[e],
                    raw.lo[e],
                    raw.hi[e],
                    smooth.mean[e],
                    smooth.lo[e],
                    smooth.hi[e]
                );
            }
        }
    }
    out
}

/// The seeds as the summary lists them: `1..=30` for a range, else each one.
fn seeds_in_words(seeds: &[u64]) -> String {
    let contiguous = seeds.windows(2).all(|p| p[0].checked_add(1) == Some(p[1]));
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(z)) if contiguous => format!("{a}..={z}"),
        _ => (seeds.iter().map(u64::to_string))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

/// The summary's opening: the command, the version and every setting.
pub fn preamble(experiment: Experiment, settings: &Settings, command: &str) -> String {
    let b = &settings.base;
    let seeds = &settings.seeds;
    format!(
        "# sorter experiment {experiment}\n\n\
         `{command}` (sorter {}; `--jobs` changes nothing in the results and is not recorded)\n\n\
         - seeds: {} ({})\n\
         - episodes alone after training: {}; summary windows {}\n\
         - teaching: {} taught episodes by the {} teacher (unless a row says otherwise); pi model {}; {}\n\
         - confidence: {} (unless a row says otherwise){}\n\
         - room: {} ({} objects, {} baskets, {} positions){}\n\
         - exp1's start schedule: {} (blocks counted after training; the training shows the first block's start)\n\
         - intervals: 95% over seeds (Student's t); none is printed for one seed\n\n",
        env!("CARGO_PKG_VERSION"),
        seeds.len(),
        seeds_in_words(seeds),
        settings.episodes,
        windows(settings.episodes as usize)
            .iter()
            .map(|(a, z)| format!("{a}-{z}"))
            .collect::<Vec<_>>()
            .join(", "),
        b.train_episodes,
        b.teacher,
        b.pi_form,
        if b.learn_from_rewards {
            "the robot relearns from examples its rewards earn"
        } else {
            "teacher's examples only, learned once (--teacher-only)"
        },
        b.confidence,
        match (experiment, b.ask_budget) {
            (Experiment::Ask, _) =>
                "; questions the robot may ask per run: as each row says".into(),
            (_, 0) => String::new(),
            (_, n) => format!("; questions the robot may ask per run: {n}"),
        },
        b.layout.name,
        b.layout.objects,
        b.layout.baskets,
        b.layout.positions.len(),
        if experiment == Experiment::Transfer || experiment == Experiment::All {
            format!(
                "; transfer runs in {} ({} objects, {} baskets, {} positions, random starts)",
                settings.transfer_layout.name,
                settings.transfer_layout.objects,
                settings.transfer_layout.baskets,
                settings.transfer_layout.positions.len()
            )
        } else {
            String::new()
        },
        settings.blocks(),
    )
}

/// The table of every arm: return, wrong drops and steps over the three windows, when
/// the smoothed return reaches the optimum's neighbourhood, when wrong drops stop, and
/// who decides.
pub fn summary_table(
    experiment: Experiment,
    settings: &Settings,
    arms: &[Arm],
    runs: &[Run],
) -> String {
    let w = windows(settings.episodes as usize);
    let mut out = summary_header(&w);
    // the optimum of the episodes each group of arms meets: arms with the same start
    // schedule, taught episodes and room meet the same starts (the start stream is the
    // seed's own); confidence and demos have several groups
    let meets = |a: &Arm| (a.teaching.start, a.teaching.episodes, a.transferred);
    let mut optimal: Vec<(&Arm, [Vec<Vec<f64>>; 2])> = Vec::new();
    for arm in arms {
        let of_arm = runs_of(runs, arm);
        out.push_str(&arm_row(&label(experiment, arm), &of_arm, &w));
        if !optimal.iter().any(|(a, _)| meets(a) == meets(arm)) {
            let of_group = [OPTIMAL_RETURN, OPTIMAL_STEPS].map(|f| per_episode(&of_arm, f));
            optimal.push((arm, of_group));
        }
    }
    let groups = optimal.len();
    for (arm, [ret, steps]) in optimal {
        let name = match groups {
            1 => "optimal".to_string(),
            _ => format!("optimal, the starts of {}", label(experiment, arm)),
        };
        out.push_str(&optimal_row(&name, &ret, &steps, &w));
    }
    out
}

/// The summary's two header lines, a column per measure and window.
fn summary_header(w: &[(usize, usize)]) -> String {
    let mut out = String::from("| agent | seeds |");
    for what in ["return", "wrong drops / episode", "steps"] {
        for &(a, z) in w {
            let _ = write!(out, " {what} {a}-{z} |");
        }
    }
    out.push_str(" smoothed return within 5% of optimal from episode | wrong drops under 0.05 from episode (seeds never) | decisions pi / Phi / Q (last window) | model learnings per run |\n");
    out.push_str(&"| --- ".repeat(2 + 3 * w.len() + 4));
    out.push_str("|\n");
    out
}

/// One arm's line of the summary, over its runs `of_arm`.
fn arm_row(label: &str, of_arm: &[&Run], w: &[(usize, usize)]) -> String {
    let mut out = format!("| {label} | {} |", of_arm.len());
    for (f, d) in [(RETURN, 2), (WRONG_DROPS, 3), (STEPS, 2)] {
        window_cells(&mut out, &per_episode(of_arm, f), w, d);
    }
    let ret = smoothed_curve(&per_episode(of_arm, RETURN), SMOOTHING).mean;
    let best = smoothed_curve(&per_episode(of_arm, OPTIMAL_RETURN), SMOOTHING).mean;
    let near = stays_within(&ret, &best, NEAR_OPTIMAL).map_or("never".into(), |e| e.to_string());
    let shares: Vec<String> = SHARES
        .iter()
        .map(|(_, f)| {
            format!(
                "{:.2}",
                window_mean(&per_episode(of_arm, *f), w[w.len() - 1]).0
            )
        })
        .collect();
    let learnings: Vec<f64> = of_arm.iter().map(|r| f64::from(r.learnings)).collect();
    let _ = writeln!(
        out,
        " {near} | {} | {} | {} |",
        settled_cell(of_arm),
        shares.join(" / "),
        learnings_cell(&learnings)
    );
    out
}

/// The model learnings per run (one count a run), their mean with its interval.
pub(super) fn learnings_cell(per_run: &[f64]) -> String {
    let (m, h) = mean_ci(per_run);
    with_interval(m, h, per_run.len(), 1)
}

/// The episode from which wrong drops stay under 0.05, over the seeds that get there,
/// and how many never do.
fn settled_cell(of_arm: &[&Run]) -> String {
    let reached: Vec<f64> = of_arm
        .iter()
        .filter_map(|r| settled_at(&r.history, SETTLE_WINDOW, SETTLED_BELOW))
        .map(|e| (e + 1) as f64)
        .collect();
    let never = of_arm.len() - reached.len();
    if reached.is_empty() {
        format!("- ({never})")
    } else {
        let (m, h) = mean_ci(&reached);
        format!("{} ({never})", with_interval(m, h, reached.len(), 0))
    }
}

/// A group's optimal line: the optimum's return and steps, and no wrong drops.
fn optimal_row(name: &str, ret: &[Vec<f64>], steps: &[Vec<f64>], w: &[(usize, usize)]) -> String {
    let mut out = format!("| {name} | {} |", ret.len());
    window_cells(&mut out, ret, w, 2);
    out.push_str(&" 0 |".repeat(w.len()));
    window_cells(&mut out, steps, w, 2);
    out.push_str(" | | | |\n");
    out
}

/// A cell per window: the mean over the runs of `values` (one list per run), with its
/// interval when there are several.
fn window_cells(out: &mut String, values: &[Vec<f64>], w: &[(usize, usize)], decimals: usize) {
    for &win in w {
        let (m, h) = window_mean(values, win);
        let _ = write!(out, " {} |", with_interval(m, h, values.len(), decimals));
    }
}

/// fig4: the share of decisions each model takes, over the summary windows, beside the
/// episode length.
pub fn shares_table(settings: &Settings, arm: &Arm, runs: &[Run]) -> String {
    let of_arm = runs_of(runs, arm);
    let n = of_arm.len();
    let mut out =
        String::from("| episodes | pi | Phi | Q | steps |\n| --- | --- | --- | --- | --- |\n");
    for win in windows(settings.episodes as usize) {
        let cells: Vec<String> = SHARES
            .iter()
            .map(|(_, f)| *f)
            .chain([STEPS])
            .map(|f| {
                let (m, h) = window_mean(&per_episode(&of_arm, f), win);
                with_interval(m, h, n, 3)
            })
            .collect();
        let _ = writeln!(out, "| {}-{} | {} |", win.0, win.1, cells.join(" | "));
    }
    out
}

/// Experiment 1 block by block: the return over the first episodes after each colour
/// change and over the block's last episodes.
pub fn blocks_table(settings: &Settings, arms: &[Arm], runs: &[Run]) -> String {
    let StartMode::Blocks(n) = settings.blocks() else {
        return String::new();
    };
    let n = n as usize;
    let head = 20.min(n);
    let tail = super::series::WINDOW.min(n);
    let mut out = format!(
        "| agent | block | return, its first {head} episodes | return, its last {tail} | wrong drops / episode, first {head} | wrong drops, last {tail} |\n| --- | --- | --- | --- | --- | --- |\n"
    );
    for arm in arms {
        let of_arm = runs_of(runs, arm);
        let ret = per_episode(&of_arm, RETURN);
        let wrong = per_episode(&of_arm, WRONG_DROPS);
        let seeds = of_arm.len();
        // whole blocks only: a last one cut short by the run's end has no last window
        for b in 0..settings.episodes as usize / n {
            let first = (b * n + 1, b * n + head);
            let last = ((b + 1) * n - tail + 1, (b + 1) * n);
            let c = |v: &[Vec<f64>], win, d| {
                let (m, h) = window_mean(v, win);
                with_interval(m, h, seeds, d)
            };
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {} |",
                label(Experiment::Exp1, arm),
                b + 1,
                c(&ret, first, 2),
                c(&ret, last, 2),
                c(&wrong, first, 3),
                c(&wrong, last, 3)
            );
        }
    }
    out
}

/// Table 1: the Goto(basket) formulas learned from the teaching, over seeds, with their
/// weights; then how the models decide at the probe states.
pub fn formulas_table(runs: &[&Run]) -> String {
    let mut found: Vec<(String, Vec<f64>)> = vec![];
    for run in runs {
        let Some(models) = &run.taught_formulas else {
            continue;
        };
        for (_, formulas) in models.iter().filter(|(title, _)| title == "GotoBasket") {
            for (w, text) in formulas.iter().cloned() {
                match found.iter_mut().find(|(t, _)| *t == text) {
                    Some((_, ws)) => ws.push(w),
                    None => found.push((text, vec![w])),
                }
            }
        }
    }
    found.sort_by(|a, b| b.1.len().cmp(&a.1.len()).then(a.0.cmp(&b.0)));
    let seeds = runs.len();
    let mut out = String::from(
        "| formula of GotoBasket (learned from the teaching) | colour rule | seeds | weight | weight range |\n| --- | --- | --- | --- | --- |\n",
    );
    for (text, ws) in &found {
        if ws.iter().any(|w| !w.is_finite()) {
            let _ = writeln!(
                out,
                "| `{text}` (hard) | | {} of {seeds} | hard | |",
                ws.len()
            );
            continue;
        }
        let (m, h) = mean_ci(ws);
        let (lo, hi) = ws
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &w| {
                (a.min(w), b.max(w))
            });
        let _ = writeln!(
            out,
            "| `{text}` | {} | {} of {seeds} | {} | {lo:.2} to {hi:.2} |",
            if ws.iter().all(|&w| is_colour_rule(w, text)) {
                "yes"
            } else {
                ""
            },
            ws.len(),
            with_interval(m, h, ws.len(), 2),
        );
    }
    let with_rule = runs
        .iter()
        .filter(|r| {
            r.taught_formulas.as_ref().is_some_and(|m| {
                m.iter()
                    .filter(|(title, _)| title == "GotoBasket")
                    .any(|(_, fs)| fs.iter().any(|(w, t)| is_colour_rule(*w, t)))
            })
        })
        .count();
    let _ = writeln!(
        out,
        "\nA formula linking the basket's colour to the carried object's (`colorequal` with `Carrying`) was learned in {with_rule} of {seeds} seeds.\n"
    );
    let outcomes: Vec<RuleOutcome> = runs.iter().filter_map(|r| r.rule).collect();
    out.push_str(&rules_markdown(&outcomes));
    let ends: Vec<(u64, &super::suite::Formulas)> = (runs.iter())
        .filter_map(|r| Some((r.seed, r.end_formulas.as_ref()?)))
        .collect();
    out.push('\n');
    out.push_str(&colour_clauses_markdown(&ends));
    out
}

/// The teacher's inputs of a run: a gesture per taught step, and the questions it
/// answered (the review's and those of the episodes alone).
pub(super) fn total_inputs(run: &Run) -> f64 {
    let gestures: u32 = (run.history.iter())
        .filter(|r| r.phase == Phase::Train)
        .map(|r| r.steps)
        .sum();
    f64::from(gestures + run.questions)
}

/// Per arm of the ask experiment: the teacher's inputs (gestures and questions), and the
/// return and wrong drops of the first window alone.
fn effort_table(settings: &Settings, arms: &[Arm], runs: &[Run]) -> String {
    let first = windows(settings.episodes as usize)[0];
    let mut out = format!(
        "| agent | seeds | teacher's inputs (gestures + questions) | questions asked | return {0}-{1} | wrong drops / episode {0}-{1} |\n| --- | --- | --- | --- | --- | --- |\n",
        first.0, first.1
    );
    for arm in arms {
        let of_arm = runs_of(runs, arm);
        let total: Vec<f64> = of_arm.iter().map(|r| total_inputs(r)).collect();
        let asked: Vec<f64> = of_arm.iter().map(|r| f64::from(r.questions)).collect();
        let n = of_arm.len();
        let cell = |(m, h): (f64, f64), decimals| with_interval(m, h, n, decimals);
        let ret = window_mean(&per_episode(&of_arm, RETURN), first);
        let wrong = window_mean(&per_episode(&of_arm, WRONG_DROPS), first);
        let _ = writeln!(
            out,
            "| {} | {n} | {} | {} | {} | {} |",
            label(Experiment::Ask, arm),
            cell(mean_ci(&total), 1),
            cell(mean_ci(&asked), 1),
            cell(ret, 2),
            cell(wrong, 3),
        );
    }
    out
}

/// `summary.md` of `experiment`.
pub fn summary(experiment: Experiment, settings: &Settings, runs: &[Run], command: &str) -> String {
    let arms = settings.arms(experiment);
    let mut out = preamble(experiment, settings, command);
    out.push_str(&summary_table(experiment, settings, &arms, runs));
    match experiment {
        Experiment::Exp1 => {
            out.push_str("\nBlock by block (a colour is replaced by a never-seen one at the start of every block after the first):\n\n");
            out.push_str(&blocks_table(settings, &arms, runs));
        }
        Experiment::Fig4 => {
            out.push_str(
                "\nIF's decisions taken by each model (mean over seeds of each run's share):\n\n",
            );
            out.push_str(&shares_table(settings, &arms[0], runs));
        }
        Experiment::Table1 => {
            out.push('\n');
            out.push_str(&formulas_table(&runs_of(runs, &arms[0])));
        }
        Experiment::Ask => {
            out.push_str(
                "\nThe teacher's effort beside what it buys in the first episodes alone:\n\n",
            );
            out.push_str(&effort_table(settings, &arms, runs));
        }
        _ => {}
    }
    out
}

/// Every file of `experiment`'s report, figures last: `command` as the summary records
/// it, `args` its words after `sorter` (for a merge to read back).
pub fn report(
    experiment: Experiment,
    settings: &Settings,
    runs: &[Run],
    command: &str,
    args: &[String],
) -> Result<Vec<ReportFile>, SvgError> {
    let arms = settings.arms(experiment);
    let [summary_md, runs_csv, curves, parts] = FILES.map(String::from);
    let mut files = vec![
        (summary_md, summary(experiment, settings, runs, command)),
        (runs_csv, long_csv(experiment, settings, &arms, runs)),
        (curves, curves_csv(experiment, &arms, runs)),
        (parts, parts_toml(experiment, settings, runs, args)),
    ];
    for figure in figures_of(experiment, settings) {
        let text = svg(&chart(experiment, settings, &figure, runs))?;
        files.push((figure.file, text));
    }
    if experiment == Experiment::Ask {
        let chart = effort_chart(settings, &arms, runs);
        files.push((EFFORT_FILE.into(), points_svg(&chart)?));
    }
    Ok(files)
}
