//! The scenario reference in the book (`book/src/reference/`) cannot drift from the code:
//! every keyword each system kind accepts (read from its deserializer) is on the kind's page,
//! every keyword on a page is accepted, each page states the kind's phases as the code
//! schedules them, and the values page lists every cell property under its output name.

use std::collections::BTreeSet;

use grist::euler::Property;
use grist::scenario::{SYSTEM_KINDS, systems::*};
use serde::de::{self, DeserializeOwned, Deserializer, Visitor};

/// A deserializer that records the field list a struct's `Deserialize` asks for, then stops.
struct Probe<'a>(&'a mut Option<&'static [&'static str]>);

impl<'de> Deserializer<'de> for Probe<'_> {
    type Error = de::value::Error;
    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("not a keyword struct"))
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Self::Error> {
        *self.0 = Some(fields);
        Err(de::Error::custom("probed"))
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 u8 u16 u32 u64 f32 f64 char str string bytes byte_buf option unit
        unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
    }
}

/// The keywords the keyword struct `T` accepts.
fn keywords<T: DeserializeOwned>() -> BTreeSet<String> {
    let mut fields = None;
    let _ = T::deserialize(Probe(&mut fields));
    fields
        .expect("a keyword struct")
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// Every kind with the keywords its deserializer accepts.
fn accepted() -> Vec<(&'static str, BTreeSet<String>)> {
    vec![
        ("Gravity", keywords::<GravityDef>()),
        ("Contacts", keywords::<ContactsDef>()),
        ("DumpParticles", keywords::<DumpParticlesDef>()),
        ("EulerAverage", keywords::<EulerAverageDef>()),
        ("TemporalAverage", keywords::<TemporalAverageDef>()),
        ("SteadyState", keywords::<SteadyStateDef>()),
        ("DumpEuler", keywords::<DumpEulerDef>()),
        ("AddForceSteadyState", keywords::<AddForceSteadyStateDef>()),
        ("Mixing", keywords::<MixingDef>()),
        ("Residence", keywords::<ResidenceDef>()),
        ("Restart", keywords::<RestartDef>()),
    ]
}

fn book(path: &str) -> String {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("book/src")
        .join(path);
    std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
}

/// The first-column names of a page's tables: rows `` | `name` | ... ``.
fn table_names(page: &str) -> BTreeSet<String> {
    page.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`'))
        .map(|(name, _)| name.to_owned())
        .collect()
}

#[test]
fn every_kind_has_a_page_with_exactly_the_keywords_the_code_accepts() {
    let kinds = accepted();
    let listed: Vec<&str> = kinds.iter().map(|k| k.0).collect();
    assert_eq!(
        listed, SYSTEM_KINDS,
        "a system kind was added: give it a page and a line here"
    );
    let index = book("reference/index.md");
    let summary = book("SUMMARY.md");
    for (kind, accepted) in &kinds {
        let page = book(&format!("reference/{kind}.md"));
        assert!(page.starts_with(&format!("# `{kind}`\n")), "{kind}: title");
        let documented = table_names(&page);
        let missing: Vec<_> = accepted.difference(&documented).collect();
        let unknown: Vec<_> = documented.difference(accepted).collect();
        assert!(
            missing.is_empty() && unknown.is_empty(),
            "{kind}: keywords missing from its page {missing:?}, on its page but not accepted {unknown:?}"
        );
        assert!(
            index.contains(&format!("[`{kind}`]({kind}.md)")),
            "{kind}: index"
        );
        assert!(
            summary.contains(&format!("(reference/{kind}.md)")),
            "{kind}: SUMMARY"
        );
    }
}

#[test]
fn every_page_states_the_phases_the_code_schedules() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["tests/scenarios/good", "assets/scenarios"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = e.unwrap().path();
            if path.extension().is_some_and(|x| x == "ron") {
                files.push(path);
            }
        }
    }
    let mut seen = BTreeSet::new();
    for file in files {
        let loaded = grist::scenario::load(&file, None)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        for def in &loaded.plan.scenario.systems {
            let phases: Vec<String> = def
                .spec()
                .phases()
                .iter()
                .map(|p| format!("`{p:?}`"))
                .collect();
            let line = format!("**Phases:** {}", phases.join(", "));
            let page = book(&format!("reference/{}.md", def.kind()));
            // A kind whose phases depend on its keywords has one line per case, the case in
            // parentheses.
            let stated = page
                .lines()
                .any(|l| l == line || l.starts_with(&format!("{line} (")));
            assert!(stated, "{}: expected {line}", def.kind());
            seen.insert(def.kind());
        }
    }
    let all: BTreeSet<&str> = SYSTEM_KINDS.iter().copied().collect();
    assert_eq!(seen, all, "the bundled scenarios must use every kind");
}

#[test]
fn the_values_page_lists_every_property_by_its_output_name() {
    let page = book("reference/values.md");
    let documented = table_names(&page);
    for p in Property::ALL {
        let name = format!("{p:?}");
        assert!(documented.contains(&name), "{name} missing");
        assert!(
            page.contains(&format!("| `{name}` | `{}` |", p.name())),
            "{name}: output name"
        );
    }
}
