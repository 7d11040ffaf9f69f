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

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn merge_deep_merges_tables_and_replaces_everything_else() {
        let mut base = table(
            "a = 1\nlist = [1, 2]\n[t]\nx = 1.0\ny = 2.0\n[t.inner]\nk = \"base\"\nkeep = true\n",
        );
        let top = table("list = [3]\nnew = \"n\"\n[t]\ny = 5.0\n[t.inner]\nk = \"top\"\n");
        merge(&mut base, top);
        assert_eq!(
            base,
            table(
                "a = 1\nlist = [3]\nnew = \"n\"\n[t]\nx = 1.0\ny = 5.0\n\
                 [t.inner]\nk = \"top\"\nkeep = true\n"
            )
        );
        // A table over a scalar (and the reverse) replaces it.
        let mut base = table("a = 1\n[b]\nx = 1\n");
        merge(&mut base, table("b = 2\n[a]\ny = 3\n"));
        assert_eq!(base, table("b = 2\n[a]\ny = 3\n"));
    }

    #[test]
    fn set_value_creates_tables_and_keeps_a_float_a_float() {
        let mut t = table("[controller.speed]\nk_omega = -1000.0\n");
        set_value(
            &mut t,
            "controller.speed.k_omega",
            toml::Value::Integer(-300),
        )
        .unwrap();
        assert_eq!(
            t["controller"]["speed"]["k_omega"],
            toml::Value::Float(-300.0)
        );
        set_value(&mut t, "plant.machine.r_r", toml::Value::Float(2.0)).unwrap();
        assert_eq!(t["plant"]["machine"]["r_r"], toml::Value::Float(2.0));
        // An integer for a key not set before stays an integer.
        set_value(&mut t, "seed", toml::Value::Integer(3)).unwrap();
        assert_eq!(t["seed"], toml::Value::Integer(3));
        assert_eq!(
            set_value(
                &mut t,
                "controller.speed.k_omega.x",
                toml::Value::Integer(1)
            ),
            Err("`k_omega` is not a table".to_string())
        );
        assert_eq!(
            set_value(&mut t, "controller..k", toml::Value::Integer(1)),
            Err("an empty key segment".to_string())
        );
    }

    #[test]
    fn set_key_parses_toml_values_and_falls_back_to_a_string() {
        let mut t = toml::Table::new();
        set_key(&mut t, "a", "1.5").unwrap();
        set_key(&mut t, "b", "[[0.0, 1.0]]").unwrap();
        set_key(&mut t, "c", "ideal").unwrap();
        set_key(&mut t, "d", "\"quoted\"").unwrap();
        assert_eq!(
            t,
            table("a = 1.5\nb = [[0.0, 1.0]]\nc = \"ideal\"\nd = \"quoted\"\n")
        );
    }

    #[test]
    fn extends_merges_over_the_base_without_its_variants() {
        let (source, t) = read_tree("robust-inertia", 0).unwrap();
        assert_eq!(source, "robust-inertia");
        // From speed-steps.
        assert_eq!(t["sampling"]["t_s"], toml::Value::Float(2e-4));
        assert_eq!(t["name"], toml::Value::String("robust-inertia".into()));
        // A file's own variants stay; a base's are not inherited.
        let (_, compare) = read_tree("compare-smc", 0).unwrap();
        assert!(compare.get("variants").is_none());
    }

    #[test]
    fn an_extends_cycle_is_refused_by_key() {
        let dir = std::env::temp_dir().join(format!("host-sim-tree-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a.toml"), "name = \"a\"\nextends = \"b.toml\"\n").unwrap();
        std::fs::write(dir.join("b.toml"), "name = \"b\"\nextends = \"a.toml\"\n").unwrap();
        let e = read_tree(dir.join("a.toml").to_str().unwrap(), 0).unwrap_err();
        assert_eq!(e.key, "extends");
        assert!(e.reason.contains("too deep"), "{e}");
    }
}
