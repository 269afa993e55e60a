//! The live controller's configuration (the TOML of `uee control --config`), loaded once for
//! every job and front end: `uee control`, `uee fit`, `uee pilot`, `uee.LiveController` and
//! `uee.fit`. Errors name the file, the line and the key.

use std::path::{Path, PathBuf};

use uee_embodiment::{ControllerError, LiveConfig, LiveController};

use crate::{inputs, Error, Result};

/// Where a configuration comes from.
#[derive(Clone, Debug, Default)]
pub enum ConfigSource {
    /// The paper's UEE, bins as input.
    #[default]
    Default,
    /// A TOML file.
    File(PathBuf),
    /// TOML text; `origin` names it in messages (e.g. "config").
    Text { text: String, origin: String },
}

impl ConfigSource {
    /// Where the configuration comes from, as messages name it.
    pub fn origin(&self) -> String {
        match self {
            Self::Default => "the default configuration".into(),
            Self::File(path) => path.display().to_string(),
            Self::Text { origin, .. } => origin.clone(),
        }
    }

    /// A file when `path` is given, else the default.
    pub fn file_or_default(path: Option<&Path>) -> Self {
        path.map_or(Self::Default, |p| Self::File(p.to_path_buf()))
    }
}

/// The controller the configuration describes, built and checked as `uee control` builds it.
pub fn live_controller(source: &ConfigSource) -> Result<LiveController> {
    let (text, origin) = match source {
        ConfigSource::Default => {
            return LiveController::new(LiveConfig::default())
                .map_err(|e| Error::failed(format!("the default configuration: {e}")))
        }
        ConfigSource::File(path) => (inputs::read_text(path)?, source.origin()),
        ConfigSource::Text { text, .. } => (text.clone(), source.origin()),
    };
    let config: LiveConfig = toml::from_str(&text).map_err(|e| Error::usage(format!("{origin}: {e}")))?;
    LiveController::new(config).map_err(|e| located(&e, &text, &origin))
}

/// The configuration alone (checked as [`live_controller`] checks it).
pub fn live_config(source: &ConfigSource) -> Result<LiveConfig> {
    live_controller(source).map(|c| c.config().clone())
}

/// A controller's complaint about its configuration, at the key's line of `text`.
fn located(e: &ControllerError, text: &str, origin: &str) -> Error {
    match e {
        ControllerError::Config { field, why } => {
            let mut key: Vec<&str> = if field.starts_with("calibration.") || field.starts_with("signals.") {
                vec![]
            } else {
                vec!["controller"]
            };
            key.extend(field.split('.'));
            let line = uee_study::experiment::line_of_key(text, &key).map(|l| format!(":{l}")).unwrap_or_default();
            Error::usage(format!("{origin}{line}: {}: {why}", key.join(".")))
        }
        other => Error::usage(format!("{origin}: {other}")),
    }
}
