//! The value tree of a scenario: reading with `extends`, deep merge, and
//! dotted-key edits. This is the only place where settings are addressed
//! by dotted strings (the user's edge: `--set`, `[[variants]]`, sweeps).

use std::path::{Path, PathBuf};

use super::builtin::BUILTIN;
use super::{ScenarioError, err};

const MAX_EXTENDS: usize = 4;

/// Reads the TOML of a built-in name or a path, resolving `extends`.
pub(super) fn read_tree(
    name_or_path: &str,
    depth: usize,
) -> Result<(String, toml::Table), ScenarioError> {
    let (source, text, dir) =
        if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            (name_or_path.to_string(), text.to_string(), None)
        } else {
            let path = PathBuf::from(name_or_path);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                let known: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                err(
                    name_or_path,
                    "",
                    format!(
                        "not a built-in scenario ({}) and not readable as a file: {e}",
                        known.join(", ")
                    ),
                )
            })?;
            (
                path.display().to_string(),
                text,
                path.parent().map(Path::to_path_buf),
            )
        };
    let mut tree: toml::Table =
        toml::from_str(&text).map_err(|e| err(&source, "", e.to_string()))?;
    if let Some(base) = tree.get("extends").cloned() {
        let base = base
            .as_str()
            .ok_or_else(|| {
                err(
                    &source,
                    "extends",
                    "must be a string: a scenario name or a path",
                )
            })?
            .to_string();
        if depth >= MAX_EXTENDS {
            return Err(err(&source, "extends", "too deep (a cycle?)"));
        }
        let resolved = match (&dir, BUILTIN.iter().any(|(n, _)| *n == base)) {
            (_, true) => base.clone(),
            (Some(d), false) => d.join(&base).display().to_string(),
            (None, false) => base.clone(),
        };
        let (_, mut base_tree) = read_tree(&resolved, depth + 1)?;
        // The base's variants are not inherited.
        base_tree.remove("variants");
        merge(&mut base_tree, tree);
        tree = base_tree;
    }
    Ok((source, tree))
}

/// Deep-merges `top` over `base`: tables merge, everything else replaces.
pub(super) fn merge(base: &mut toml::Table, top: toml::Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Applies `key=value` from the command line; the value is TOML (a number, a
/// quoted string, a boolean, an array).
pub(super) fn set_key(tree: &mut toml::Table, key: &str, value: &str) -> Result<(), String> {
    let parsed: toml::Table = toml::from_str(&format!("v = {value}"))
        .or_else(|_| toml::from_str(&format!("v = {:?}", value)))
        .map_err(|e| format!("cannot parse the value `{value}`: {e}"))?;
    let v = parsed.get("v").cloned().ok_or("empty value")?;
    set_value(tree, key, v)
}

/// Sets a dotted key in the tree, creating tables; an integer given for an
/// existing float becomes a float.
pub fn set_value(tree: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("an empty key segment".into());
    }
    let mut t = tree;
    for p in &parts[..parts.len() - 1] {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    let last = parts[parts.len() - 1];
    let value = match (t.get(last), value) {
        (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (_, v) => v,
    };
    t.insert(last.to_string(), value);
    Ok(())
}
