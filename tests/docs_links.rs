//! Every relative link and image in `README.md` and the book (`docs/*.md`) points at a file or
//! folder that exists, and every page of `docs/SUMMARY.md` exists. (Links with a scheme, such
//! as `https:`, and in-page anchors are not followed.)
use std::path::{Path, PathBuf};

/// The targets of `[text](target)` and `![alt](target)` in a Markdown text, outside code
/// blocks and code spans.
fn link_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_fence = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        // drop code spans
        let mut plain = String::new();
        let mut in_code = false;
        for ch in line.chars() {
            if ch == '`' {
                in_code = !in_code;
            } else if !in_code {
                plain.push(ch);
            }
        }
        let mut rest = plain.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(j) = after.find(')') else { break };
            out.push(after[..j].trim().to_string());
            rest = &after[j + 1..];
        }
    }
    out
}

fn is_local(target: &str) -> bool {
    !(target.is_empty()
        || target.starts_with('#')
        || target.contains("://")
        || target.starts_with("mailto:"))
}

fn check(file: &Path, broken: &mut Vec<String>) {
    let text = std::fs::read_to_string(file).unwrap();
    let dir = file.parent().unwrap();
    for t in link_targets(&text) {
        if !is_local(&t) {
            continue;
        }
        let path = t.split('#').next().unwrap();
        let path = path.split_whitespace().next().unwrap_or(path);
        if !dir.join(path).exists() {
            broken.push(format!("{}: `{t}`", file.display()));
        }
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn book_pages() -> Vec<PathBuf> {
    let mut pages: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    pages.sort();
    pages
}

#[test]
fn every_relative_link_and_image_resolves() {
    let mut files = vec![root().join("README.md"), root().join("model/README.md")];
    files.extend(book_pages());
    assert!(files.len() > 10, "the book has its pages: {files:?}");
    let mut broken = Vec::new();
    for f in &files {
        check(f, &mut broken);
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn the_summary_lists_every_page_and_each_exists() {
    let summary = std::fs::read_to_string(root().join("docs/SUMMARY.md")).unwrap();
    let listed: Vec<String> = link_targets(&summary);
    for page in book_pages() {
        let name = page.file_name().unwrap().to_str().unwrap().to_string();
        if name == "SUMMARY.md" {
            continue;
        }
        assert!(
            listed.contains(&name),
            "docs/SUMMARY.md does not list {name}"
        );
    }
    for l in &listed {
        assert!(
            root().join("docs").join(l).exists(),
            "SUMMARY.md lists {l}, which does not exist"
        );
    }
}

#[test]
fn the_link_reader_finds_links_and_skips_code() {
    let t = "see [a](x.md) and ![b](img/c.png)\n`[no](code.md)`\n```\n[no](fenced.md)\n```\n[c](https://e.org) [d](#anchor)";
    let found = link_targets(t);
    assert_eq!(found, ["x.md", "img/c.png", "https://e.org", "#anchor"]);
    assert!(!is_local("https://e.org") && !is_local("#anchor") && is_local("x.md"));
}
