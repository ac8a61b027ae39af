//! Every "methods.md §4.6"-style citation in the repository resolves to a heading of that file
//! in docs/: the code's comments, the tests, the result notes and the scripts cite docs/ by
//! section number, and a renumbered or missing section would leave them pointing nowhere.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const DOCS: [&str; 4] = ["methods.md", "tasks.md", "kinematics.md", "rust-stack.md"];
const CITING: [&str; 6] = ["rs", "md", "toml", "py", "sh", "ipynb"];

/// The section numbers of a Markdown file's headings: `### 3.5 Discrepancy` gives "3.5",
/// `## 3. L2C2` gives "3".
fn sections(markdown: &str) -> BTreeSet<String> {
    markdown
        .lines()
        .filter(|l| l.starts_with('#'))
        .filter_map(|l| l.trim_start_matches('#').split_whitespace().next())
        .map(|n| n.trim_start_matches('§').trim_end_matches('.').to_string())
        .filter(|n| n.starts_with(|c: char| c.is_ascii_digit()))
        .collect()
}

/// The (docs file, section) pairs a text cites: each docs file name, then every "§N.M" up to
/// the end of that citation (a closing bracket, a semicolon, a full stop before a space, or
/// the end of the line), e.g. "tasks.md §2.3, §6" gives ("tasks.md", "2.3") and ("tasks.md", "6").
fn citations(text: &str) -> Vec<(&'static str, String)> {
    let mut out: Vec<(usize, &'static str, String)> = Vec::new();
    for doc in DOCS {
        for (at, _) in text.match_indices(doc) {
            // "rust-stack.md" must not count as "stack.md" of another name: the doc names share
            // no suffix, so only the character before matters for "tasks.md" in "subtasks.md".
            if text[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let rest = &text[at + doc.len()..];
            let end = rest
                .char_indices()
                .find(|&(i, c)| {
                    c == '\n'
                        || c == ')'
                        || c == ']'
                        || c == ';'
                        || (c == '.' && !rest[i + 1..].starts_with(char::is_numeric))
                })
                .map_or(rest.len(), |(i, _)| i);
            let span = &rest[..end];
            for part in span.split('§').skip(1) {
                let number: String = part.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
                let number = number.trim_end_matches('.').to_string();
                if !number.is_empty() {
                    out.push((at, doc, number));
                }
            }
        }
    }
    out.sort_by_key(|c| c.0);
    out.into_iter().map(|(_, doc, number)| (doc, number)).collect()
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let path = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if path.is_dir() {
            if !matches!(name.as_str(), "target" | ".git" | "vendor" | "node_modules") && !name.starts_with('.') {
                files(&path, out);
            }
        } else if path.extension().is_some_and(|x| CITING.contains(&x.to_string_lossy().as_ref())) {
            out.push(path);
        }
    }
}

#[test]
fn every_docs_section_citation_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let known: Vec<(&str, BTreeSet<String>)> =
        DOCS.iter().map(|d| (*d, sections(&std::fs::read_to_string(root.join("docs").join(d)).unwrap()))).collect();
    let mut all = Vec::new();
    files(root, &mut all);
    let (mut checked, mut dangling) = (0, Vec::new());
    for path in all {
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        for (doc, section) in citations(&text) {
            checked += 1;
            let heads = &known.iter().find(|(d, _)| *d == doc).unwrap().1;
            if !heads.contains(&section) {
                dangling.push(format!("{}: {doc} §{section}", path.strip_prefix(root).unwrap().display()));
            }
        }
    }
    assert!(checked > 50, "only {checked} citations found: the scanner is broken");
    assert!(dangling.is_empty(), "{} dangling docs citations:\n{}", dangling.len(), dangling.join("\n"));
}

#[test]
fn the_scanner_reads_lists_and_ranges_and_finds_what_is_missing() {
    let heads = sections("# T\n## 2. A\n### 2.3 B\n## 6. C\n#### 1.4.2 D\n");
    assert_eq!(heads, ["1.4.2", "2", "2.3", "6"].map(String::from).into_iter().collect());
    let cited = citations("see docs/tasks.md §2.3, §6 and §1.4.2). Not methods.md §7; nor subtasks.md §9.");
    let pairs: Vec<(&str, &str)> = cited.iter().map(|(d, s)| (*d, s.as_str())).collect();
    assert_eq!(pairs, [("tasks.md", "2.3"), ("tasks.md", "6"), ("tasks.md", "1.4.2"), ("methods.md", "7")]);
    assert!(!heads.contains("7"), "methods.md §7 would be reported as dangling against these headings");
    assert_eq!(citations("kinematics.md §3.14.")[0].1, "3.14", "a full stop ends the number, not its dots");
}
