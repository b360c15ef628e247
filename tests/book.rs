//! The book cannot rot: every `{{#include}}` names a file that exists and an anchor that
//! exists in it and encloses something, every relative link and image points at a file (and a
//! heading) that exists, every page is in `SUMMARY.md`, and every scenario file the book
//! includes builds and runs a few steps.

#[path = "../examples/custom_kind.rs"]
#[allow(dead_code)] // its `main` is the example's; the book's scenarios use its kind
mod custom_kind;

use std::{
    collections::BTreeSet,
    path::{Path, PathBuf},
};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("book/src")
}

/// Every page of the book, with its text.
fn pages() -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    let mut dirs = vec![src()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                let text = std::fs::read_to_string(&p).unwrap();
                out.push((p, text));
            }
        }
    }
    out.sort();
    out
}

/// The `{{#include path[:anchor]}}` directives of a page: (file, anchor).
fn includes(page: &Path, text: &str) -> Vec<(PathBuf, Option<String>)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("{{#include ") {
        let tail = &rest[i + "{{#include ".len()..];
        let end = tail.find("}}").expect("unclosed include");
        let spec = tail[..end].trim();
        let (file, anchor) = match spec.split_once(':') {
            Some((f, a)) => (f, Some(a.to_owned())),
            None => (spec, None),
        };
        out.push((page.parent().unwrap().join(file), anchor));
        rest = &tail[end..];
    }
    out
}

/// mdBook's id of a heading.
fn heading_id(heading: &str) -> String {
    heading
        .trim()
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '_' || c == '-' {
                Some(c.to_ascii_lowercase())
            } else if c.is_whitespace() {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

fn heading_ids(text: &str) -> BTreeSet<String> {
    let mut in_code = false;
    let mut ids = BTreeSet::new();
    for line in text.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
        } else if !in_code && line.starts_with('#') {
            ids.insert(heading_id(line.trim_start_matches('#')));
        }
    }
    ids
}

/// The relative link and image targets of a page, outside code.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_code = false;
    for line in text.lines() {
        if line.starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let tail = &rest[i + 2..];
            let Some(end) = tail.find(')') else { break };
            let target = &tail[..end];
            if !target.contains("://") && !target.starts_with("mailto:") {
                out.push(target.to_owned());
            }
            rest = &tail[end..];
        }
    }
    out
}

#[test]
fn every_include_names_an_existing_file_and_anchor() {
    let mut problems = Vec::new();
    let mut count = 0;
    for (page, text) in pages() {
        for (file, anchor) in includes(&page, &text) {
            count += 1;
            let name = page.file_name().unwrap().to_string_lossy().into_owned();
            let Ok(body) = std::fs::read_to_string(&file) else {
                problems.push(format!("{name}: no file {}", file.display()));
                continue;
            };
            if let Some(a) = anchor {
                let start = body.find(&format!("ANCHOR: {a}\n"));
                let end = body.find(&format!("ANCHOR_END: {a}\n"));
                match (start, end) {
                    (Some(s), Some(e)) if e > s => {
                        let inner = &body[s..e];
                        if inner.lines().count() < 3 {
                            problems.push(format!("{name}: anchor `{a}` is empty"));
                        }
                    }
                    _ => problems.push(format!("{name}: no anchor `{a}` in {}", file.display())),
                }
            }
        }
    }
    assert!(count > 20, "only {count} includes found");
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn every_relative_link_and_image_points_at_something() {
    let all = pages();
    let mut problems = Vec::new();
    for (page, text) in &all {
        let name = page.strip_prefix(src()).unwrap().display().to_string();
        for target in links(text) {
            let (file, fragment) = match target.split_once('#') {
                Some((f, frag)) => (f, Some(frag)),
                None => (target.as_str(), None),
            };
            let path = if file.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(file)
            };
            if !path.exists() {
                problems.push(format!("{name}: link to missing {target}"));
                continue;
            }
            if let Some(frag) = fragment {
                let body = std::fs::read_to_string(&path).unwrap();
                if !heading_ids(&body).contains(frag) {
                    problems.push(format!("{name}: no heading #{frag} in {file}"));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{problems:#?}");
}

#[test]
fn every_page_is_in_the_summary() {
    let summary = std::fs::read_to_string(src().join("SUMMARY.md")).unwrap();
    for (page, _) in pages() {
        let rel = page.strip_prefix(src()).unwrap().display().to_string();
        if rel != "SUMMARY.md" {
            assert!(
                summary.contains(&format!("]({rel})")),
                "{rel} not in SUMMARY.md"
            );
        }
    }
}

#[test]
fn every_scenario_the_book_includes_runs_a_few_steps() {
    let mut files = BTreeSet::new();
    for (page, text) in pages() {
        for (file, _) in includes(&page, &text) {
            if file.extension().is_some_and(|x| x == "ron") {
                files.insert(file.canonicalize().unwrap());
            }
        }
    }
    assert!(files.len() >= 5, "{files:?}");
    for file in files {
        let out = std::env::temp_dir().join(format!(
            "grist_book_{}_{}",
            file.file_stem().unwrap().to_string_lossy(),
            std::process::id()
        ));
        // The bundled kinds and the custom kind of the developers' guide.
        let loaded = grist::scenario::load_with(&file, Some(&out), &custom_kind::kinds())
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let mut sim = loaded
            .build(2)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        std::fs::create_dir_all(&out).unwrap();
        sim.world_mut()
            .resource_mut::<grist::io::OutputFiles>()
            .root = out.clone();
        let before = sim.clock().step;
        sim.run(3)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert_eq!(sim.clock().step, before + 3);
        println!(
            "{}: {} particles, 3 steps",
            file.display(),
            sim.particle_count()
        );
        let _ = std::fs::remove_dir_all(&out);
    }
}
