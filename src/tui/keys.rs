//! What a key means: [`command`] maps a key to a [`Command`] in the current mode, with
//! the open window taking the keys it needs (a prompt takes every letter).

use crate::instruct::Spoken;
use crate::tui::app::{Mode, Overlay};
use crate::tui::geometry::Dir;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// What a key means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    Quit,
    /// Esc: closes an overlay, else quits.
    Back,
    Help,
    Formulas,
    NextTab,
    /// `g`: the episode plot shows the other series.
    SwitchPlot,
    Move(Dir),
    /// The pointer to this position (a click on a thing that is not under it).
    Aim(usize),
    ScrollUp,
    ScrollDown,
    /// Left and right in the formulas: long formulas scroll sideways.
    ScrollLeft,
    ScrollRight,
    Point,
    Say(Spoken),
    /// The robot acts without an instruction.
    Act,
    /// The oracle teaches the rest of the training.
    OracleRest,
    Step,
    FinishEpisode,
    RunPause,
    Faster,
    Slower,
    FastForward,
    TeachMore,
    /// `s`: asks for a name to save under.
    Save,
    /// A character typed into the save name.
    Input(char),
    /// Backspace in the save name.
    Erase,
    /// Enter in a prompt or list.
    Confirm,
    /// Quit without asking (`y` to the question, Ctrl-C anywhere); the autosave is still
    /// written.
    QuitAnyway,
    /// `h`: the history of episodes, or back from it.
    History,
    /// `x` in the history: only the episodes with a wrong drop, or all.
    WrongOnly,
    /// Through the replayed episode.
    Replay(ReplayMove),
    /// `w`: why the decision goes as it does (in replay: the step's).
    Why,
    /// `y` to the robot's question: the option it asked about, as a taught gesture.
    Yes,
    /// `n` to the robot's question: it asks where the carried object goes instead.
    No,
    /// Esc at the robot's question: the robot acts on its own decision.
    LetItDecide,
}

/// Where a replay goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplayMove {
    Back,
    On,
    First,
    Last,
}

/// The meaning of a key in this mode, with this overlay open; `asked` while the robot's
/// question waits for an answer (`y`, `n`, Esc, or pointing with the arrows and Enter).
pub fn command(
    key: KeyEvent,
    mode: Mode,
    automatic: bool,
    overlay: Option<&Overlay>,
    asked: bool,
) -> Option<Command> {
    use Command as C;
    if key.kind == KeyEventKind::Release {
        return None;
    }
    // Ctrl-C quits at once, whatever is open (the autosave is still written)
    if key.modifiers.contains(KeyModifiers::CONTROL) && key.code == KeyCode::Char('c') {
        return Some(C::QuitAnyway);
    }
    if let Some(meaning) = overlay.and_then(|o| modal_command(o, key.code)) {
        return meaning;
    }
    if asked && overlay.is_none() {
        match key.code {
            KeyCode::Char('y') => return Some(C::Yes),
            KeyCode::Char('n') => return Some(C::No),
            KeyCode::Esc => return Some(C::LetItDecide),
            KeyCode::Enter => return Some(C::Point),
            KeyCode::Up => return Some(C::Move(Dir::Up)),
            KeyCode::Down => return Some(C::Move(Dir::Down)),
            KeyCode::Left => return Some(C::Move(Dir::Left)),
            KeyCode::Right => return Some(C::Move(Dir::Right)),
            _ => {}
        }
    }
    match key.code {
        KeyCode::Char('q') => return Some(C::Quit),
        KeyCode::Esc => return Some(C::Back),
        KeyCode::Char('?') | KeyCode::F(1) => return Some(C::Help),
        KeyCode::Char('m') => return Some(C::Formulas),
        KeyCode::Char('h') => return Some(C::History),
        KeyCode::Char('w') => return Some(C::Why),
        KeyCode::Char('s') => return Some(C::Save),
        KeyCode::Tab => return Some(C::NextTab),
        _ => {}
    }
    if matches!(overlay, Some(Overlay::Formulas | Overlay::Help)) {
        match key.code {
            KeyCode::Up | KeyCode::Char('k') => return Some(C::ScrollUp),
            KeyCode::Down | KeyCode::Char('j') => return Some(C::ScrollDown),
            KeyCode::Left if overlay == Some(&Overlay::Formulas) => return Some(C::ScrollLeft),
            KeyCode::Right if overlay == Some(&Overlay::Formulas) => return Some(C::ScrollRight),
            _ => {}
        }
    }
    let arrows = |code| match code {
        KeyCode::Up => Some(C::Move(Dir::Up)),
        KeyCode::Down => Some(C::Move(Dir::Down)),
        KeyCode::Left => Some(C::Move(Dir::Left)),
        KeyCode::Right => Some(C::Move(Dir::Right)),
        _ => None,
    };
    let speed = |code| match code {
        KeyCode::Char('+') | KeyCode::Char('=') => Some(C::Faster),
        KeyCode::Char('-') | KeyCode::Char('_') => Some(C::Slower),
        KeyCode::Char('r') => Some(C::RunPause),
        KeyCode::Char(' ') => Some(C::Step),
        _ => None,
    };
    match mode {
        Mode::Teach if automatic => speed(key.code).or_else(|| arrows(key.code)),
        Mode::Teach => match key.code {
            KeyCode::Enter => Some(C::Point),
            KeyCode::Char('p') => Some(C::Say(Spoken::Pickup)),
            KeyCode::Char('d') => Some(C::Say(Spoken::Drop)),
            KeyCode::Char('a') => Some(C::Act),
            KeyCode::Char('o') => Some(C::OracleRest),
            code => arrows(code),
        },
        Mode::Learn => None,
        Mode::Watch => match key.code {
            KeyCode::Enter => Some(C::FinishEpisode),
            KeyCode::Char('f') => Some(C::FastForward),
            KeyCode::Char('t') => Some(C::TeachMore),
            KeyCode::Char('g') => Some(C::SwitchPlot),
            code => speed(code),
        },
    }
}

/// What a key means in a window that takes every key (a prompt, a question, a list, a
/// replay): `Some(meaning)`, or None for a window that lets the others through.
fn modal_command(overlay: &Overlay, code: KeyCode) -> Option<Option<Command>> {
    use Command as C;
    Some(match (overlay, code) {
        (Overlay::SaveAs { .. }, code) => match code {
            KeyCode::Esc => Some(C::Back),
            KeyCode::Enter => Some(C::Confirm),
            KeyCode::Backspace => Some(C::Erase),
            KeyCode::Char(c) => Some(C::Input(c)),
            _ => None,
        },
        (Overlay::ConfirmQuit, code) => match code {
            KeyCode::Esc | KeyCode::Char('n') => Some(C::Back),
            KeyCode::Char('s') => Some(C::Save),
            KeyCode::Char('y') | KeyCode::Char('q') => Some(C::QuitAnyway),
            _ => None,
        },
        (Overlay::History { .. }, code) => match code {
            KeyCode::Esc | KeyCode::Char('h') => Some(C::Back),
            KeyCode::Enter => Some(C::Confirm),
            KeyCode::Up | KeyCode::Char('k') => Some(C::ScrollUp),
            KeyCode::Down | KeyCode::Char('j') => Some(C::ScrollDown),
            KeyCode::Char('x') => Some(C::WrongOnly),
            KeyCode::Char('q') => Some(C::Quit),
            KeyCode::Char('?') => Some(C::Help),
            _ => None,
        },
        (Overlay::Replay { .. }, code) => match code {
            KeyCode::Esc | KeyCode::Char('h') => Some(C::Back),
            KeyCode::Left | KeyCode::Char('[') => Some(C::Replay(ReplayMove::Back)),
            KeyCode::Right | KeyCode::Char(']') => Some(C::Replay(ReplayMove::On)),
            KeyCode::Home => Some(C::Replay(ReplayMove::First)),
            KeyCode::End => Some(C::Replay(ReplayMove::Last)),
            KeyCode::Char('w') => Some(C::Why),
            KeyCode::Char('q') => Some(C::Quit),
            _ => None,
        },
        (Overlay::Pick { .. }, code) => match code {
            KeyCode::Esc => Some(C::Back),
            KeyCode::Enter => Some(C::Confirm),
            KeyCode::Up | KeyCode::Char('k') => Some(C::ScrollUp),
            KeyCode::Down | KeyCode::Char('j') => Some(C::ScrollDown),
            KeyCode::Char('q') => Some(C::Quit),
            _ => None,
        },
        (Overlay::Offer { .. }, code) => match code {
            KeyCode::Enter | KeyCode::Char('y') => Some(C::Confirm),
            KeyCode::Esc | KeyCode::Char('n') => Some(C::Back),
            KeyCode::Char('q') => Some(C::Quit),
            _ => None,
        },
        (Overlay::Help | Overlay::Formulas | Overlay::Why, _) => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The meaning of a key with no question of the robot's waiting.
    fn command(
        key: KeyEvent,
        mode: Mode,
        automatic: bool,
        overlay: Option<&Overlay>,
    ) -> Option<Command> {
        super::command(key, mode, automatic, overlay, false)
    }

    #[test]
    fn tui_keys_answer_the_robots_question() {
        let asked =
            |c, overlay| super::command(KeyEvent::from(c), Mode::Watch, false, overlay, true);
        assert_eq!(asked(KeyCode::Char('y'), None), Some(Command::Yes));
        assert_eq!(asked(KeyCode::Char('n'), None), Some(Command::No));
        assert_eq!(asked(KeyCode::Esc, None), Some(Command::LetItDecide));
        assert_eq!(asked(KeyCode::Enter, None), Some(Command::Point));
        assert_eq!(asked(KeyCode::Up, None), Some(Command::Move(Dir::Up)));
        assert_eq!(asked(KeyCode::Char('q'), None), Some(Command::Quit));
        // a window open over the question takes its keys: Esc closes it
        assert_eq!(
            asked(KeyCode::Esc, Some(&Overlay::Why)),
            Some(Command::Back)
        );
        // without a question, y and n mean nothing after the training
        let k = KeyEvent::from(KeyCode::Char('y'));
        assert_eq!(command(k, Mode::Watch, false, None), None);
    }

    #[test]
    fn tui_keys_mean_what_the_mode_says() {
        let k = |c| KeyEvent::from(c);
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        for mode in [Mode::Teach, Mode::Learn, Mode::Watch] {
            assert_eq!(
                command(k(KeyCode::Char('q')), mode, false, None),
                Some(Command::Quit)
            );
            assert_eq!(command(ctrl_c, mode, true, None), Some(Command::QuitAnyway));
            assert_eq!(
                command(ctrl_c, mode, false, Some(&Overlay::ConfirmQuit)),
                Some(Command::QuitAnyway)
            );
            assert_eq!(
                command(k(KeyCode::Char('?')), mode, false, None),
                Some(Command::Help)
            );
        }
        assert_eq!(
            command(k(KeyCode::Enter), Mode::Teach, false, None),
            Some(Command::Point)
        );
        assert_eq!(
            command(k(KeyCode::Enter), Mode::Watch, false, None),
            Some(Command::FinishEpisode)
        );
        assert_eq!(
            command(k(KeyCode::Char('p')), Mode::Teach, false, None),
            Some(Command::Say(Spoken::Pickup))
        );
        assert_eq!(
            command(k(KeyCode::Char('d')), Mode::Teach, false, None),
            Some(Command::Say(Spoken::Drop))
        );
        assert_eq!(
            command(k(KeyCode::Left), Mode::Teach, false, None),
            Some(Command::Move(Dir::Left))
        );
        assert_eq!(
            command(k(KeyCode::Char(' ')), Mode::Teach, true, None),
            Some(Command::Step)
        );
        assert_eq!(
            command(k(KeyCode::Char('f')), Mode::Watch, false, None),
            Some(Command::FastForward)
        );
        assert_eq!(
            command(k(KeyCode::Char('f')), Mode::Learn, false, None),
            None
        );
        assert_eq!(
            command(
                k(KeyCode::Down),
                Mode::Watch,
                false,
                Some(&Overlay::Formulas)
            ),
            Some(Command::ScrollDown)
        );
        let mut release = k(KeyCode::Char('q'));
        release.kind = KeyEventKind::Release;
        assert_eq!(command(release, Mode::Teach, false, None), None);
    }
}
