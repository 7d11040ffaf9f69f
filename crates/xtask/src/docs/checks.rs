//! The cross-reference checks: design citations, links, tracker text.

use super::*;

/// Every "design.md §N" (or "design §N") in `text`, with its line.
pub(super) fn design_citations(text: &str) -> Vec<(usize, u32)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let lower = line.to_lowercase();
        let mut rest = lower.as_str();
        while let Some(at) = rest.find('§') {
            let before = rest[..at].trim_end();
            let after = &rest[at + '§'.len_utf8()..];
            rest = after;
            if !(before.ends_with("design.md") || before.ends_with("design")) {
                continue;
            }
            let digits: String = after.chars().take_while(char::is_ascii_digit).collect();
            if let Ok(n) = digits.parse() {
                out.push((i + 1, n));
            }
        }
    }
    out
}

/// The `## N.` headings of `docs/design.md`.
pub(super) fn design_sections(root: &Path) -> Result<BTreeSet<u32>, String> {
    let path = root.join("docs/design.md");
    let text = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(text
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter_map(|l| l.split_once('.'))
        .filter_map(|(n, _)| n.parse().ok())
        .collect())
}

/// Source and documentation files under `dir`, skipping build output.
pub(super) fn source_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), String> {
    if !dir.exists() {
        return Ok(());
    }
    for e in fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))? {
        let p = e.map_err(|e| e.to_string())?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            if name != "target" && !name.starts_with('.') {
                source_files(&p, out)?;
            }
        } else if p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| matches!(x, "rs" | "md" | "toml"))
        {
            out.push(p);
        }
    }
    Ok(())
}

/// Citations of missing design sections.
pub(super) fn check_citations(root: &Path) -> Result<Vec<String>, String> {
    let sections = design_sections(root)?;
    let mut files = Vec::new();
    for d in ["crates", "tests", "docs"] {
        source_files(&root.join(d), &mut files)?;
    }
    files.push(root.join("README.md"));
    files.sort();
    let mut bad = Vec::new();
    for f in files {
        let Ok(text) = fs::read_to_string(&f) else {
            continue;
        };
        for (line, n) in design_citations(&text) {
            if !sections.contains(&n) {
                bad.push(format!(
                    "{}:{line}: cites design §{n}, but docs/design.md has no heading `## {n}.`",
                    rel(root, &f)
                ));
            }
        }
    }
    Ok(bad)
}

/// Relative link and image targets of a Markdown text: `](target)`.
pub(super) fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_code = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = rest[..end].split('#').next().unwrap_or("").trim();
            if !target.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
                out.push((i + 1, target.to_string()));
            }
        }
    }
    out
}

/// Broken links, and tracker references (the name of the design file that
/// was never in the repository, "issue" and a number, "this commit", "Status
/// by issue"), in the README and `docs/`.
pub(super) fn check_pages(root: &Path, files: &[PathBuf]) -> Result<Vec<String>, String> {
    let mut bad = Vec::new();
    for f in files {
        let text = fs::read_to_string(f).map_err(|e| format!("{}: {e}", f.display()))?;
        let dir = f.parent().unwrap_or(root);
        for (line, target) in link_targets(&text) {
            if !dir.join(&target).exists() {
                bad.push(format!(
                    "{}:{line}: links to `{target}`, which does not exist",
                    rel(root, f)
                ));
            }
        }
        for (i, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            let tracker = line.contains(OLD_DESIGN)
                || lower.contains("this commit")
                || lower.contains("status by issue")
                || lower.match_indices("issue ").any(|(at, _)| {
                    lower[at + 6..]
                        .chars()
                        .next()
                        .is_some_and(|c| c.is_ascii_digit())
                });
            if tracker {
                bad.push(format!(
                    "{}:{}: a tracker reference (history goes to CHANGELOG.md): {}",
                    rel(root, f),
                    i + 1,
                    line.trim()
                ));
            }
        }
    }
    Ok(bad)
}
