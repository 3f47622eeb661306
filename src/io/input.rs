//! Input errors and TOML reading shared by every file format (designs, scenes, searches):
//! a syntax error or an unknown key names the file, the dotted key and the line.

use std::path::Path;

/// An error in an input file (design, scene, search): which file, which key, what is wrong and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {message}")]
pub struct DesignError {
    /// the file (or `<design>` for designs built in code)
    pub file: String,
    /// the key at fault (`tank.fill`), or empty for syntax errors
    pub key: String,
    /// the full message
    pub message: String,
}

impl DesignError {
    /// An error about `key`.
    pub fn key(key: &str, message: impl Into<String>) -> Self {
        DesignError {
            file: "<design>".into(),
            key: key.into(),
            message: format!("{key}: {}", message.into()),
        }
    }
    /// Attach the file name.
    pub fn in_file(mut self, file: &str) -> Self {
        self.file = file.into();
        self
    }
}

/// Parse TOML text into `T`; a syntax error or an unknown key names the file, the dotted key
/// and the line.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    file: &str,
) -> Result<T, DesignError> {
    toml::from_str(text).map_err(|e| {
        let key = e.span().map(|s| key_at(text, s.start)).unwrap_or_default();
        let detail = format!("{e}").trim_end().to_string();
        DesignError {
            file: file.into(),
            message: if key.is_empty() {
                detail
            } else {
                format!("{key}: {detail}")
            },
            key,
        }
    })
}

/// The text of an input file (`what` names its kind in the error).
pub fn read_text(path: &Path, what: &str) -> Result<String, DesignError> {
    std::fs::read_to_string(path).map_err(|e| DesignError {
        file: path.display().to_string(),
        key: String::new(),
        message: format!("cannot read the {what} file: {e}"),
    })
}

/// Read a TOML file (`what` names its kind in the error) into `T`.
pub fn read_toml<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &str,
) -> Result<T, DesignError> {
    let text = read_text(path, what)?;
    parse_toml(&text, &path.display().to_string())
}

/// The file stem of a path, or `default`.
pub fn stem_or(path: &Path, default: &str) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| default.into())
}

/// The dotted key around byte offset `pos` of a TOML text: the nearest `[table]` header above
/// plus the key on that line.
fn key_at(text: &str, pos: usize) -> String {
    let pos = pos.min(text.len());
    let before = &text[..pos];
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line_end = text[pos..]
        .find('\n')
        .map(|i| pos + i)
        .unwrap_or(text.len());
    let line = text[line_start..line_end].trim();
    let table = before
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && l.ends_with(']'))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    let key = line.split('=').next().unwrap_or("").trim();
    if line.starts_with('[') {
        return line.trim_matches(|c| c == '[' || c == ']').to_string();
    }
    match table {
        Some(t) if !key.is_empty() => format!("{t}.{key}"),
        Some(t) => t,
        None => key.to_string(),
    }
}
