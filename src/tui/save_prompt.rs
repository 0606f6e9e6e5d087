//! The save-name prompt (`s`): the name it offers, the letters typed into it, and the
//! file a typed name stands for (`saves/NAME.toml`), refused when it could name anything
//! else.

use crate::tui::app::{App, Overlay};
use crate::tui::update::{Effect, SaveKind};
use std::path::{Path, PathBuf};

/// The longest save name, in bytes.
pub const MAX_NAME: usize = 64;

/// A name typed for a save that cannot be one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SaveNameError {
    #[error("a save name is 1-64 letters, digits, - _ or . (not first), found `{0}`")]
    Malformed(String),
    #[error("`autosave` is the autosave's own name: choose another")]
    Autosave,
}

/// Whether `path` is an autosave (`autosave.toml`, or a file in an `autosave/` folder):
/// its name is not one to offer for `s`.
fn is_autosave(path: &Path) -> bool {
    path.file_stem().is_some_and(|s| s == "autosave")
        || crate::save::autosaves::in_autosave_folder(path)
}

/// The name `s` offers: the file last saved to or loaded, unless an autosave, else
/// `session`.
fn default_save_name(app: &App) -> String {
    app.save_path
        .as_deref()
        .filter(|p| !is_autosave(p))
        .and_then(Path::file_stem)
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "session".into())
}

/// A save name: letters, digits, `-`, `_` and `.`, not starting with `.`, so that it names
/// a file in `saves/` and nothing else.
fn save_path_for(name: &str) -> Result<PathBuf, SaveNameError> {
    let ok = !name.is_empty()
        && name.len() <= MAX_NAME
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !ok {
        return Err(SaveNameError::Malformed(name.escape_debug().to_string()));
    }
    if name == "autosave" {
        return Err(SaveNameError::Autosave);
    }
    Ok(PathBuf::from(crate::save::SAVES_DIR).join(format!("{name}.toml")))
}

/// `s` opens the window that names the save (to quit after it when the quit question was
/// open).
pub fn open(app: &mut App) {
    let then_quit = app.overlay == Some(Overlay::ConfirmQuit);
    app.overlay = Some(Overlay::SaveAs {
        name: default_save_name(app),
        then_quit,
    });
}

/// A typed character goes onto the save's name while it is shorter than [`MAX_NAME`]
/// bytes (a name that ends up longer is refused on Enter).
pub fn type_char(app: &mut App, ch: char) {
    if let Some(Overlay::SaveAs { name, .. }) = &mut app.overlay
        && name.len() < MAX_NAME
    {
        name.push(ch);
    }
}

/// Backspace takes the name's last character off.
pub fn erase(app: &mut App) {
    if let Some(Overlay::SaveAs { name, .. }) = &mut app.overlay {
        name.pop();
    }
}

/// Enter in the prompt: the save under the typed name, or the prompt kept open with what
/// is wrong with the name.
pub fn confirm(app: &mut App, name: String, then_quit: bool) -> Option<Effect> {
    match save_path_for(&name) {
        Ok(path) => Some(Effect::Save {
            save: SaveKind::User { then_quit },
            path,
            text: crate::save::to_toml(&app.session),
        }),
        Err(e) => {
            app.message = e.to_string();
            app.overlay = Some(Overlay::SaveAs { name, then_quit });
            None
        }
    }
}
