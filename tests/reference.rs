//! The scenario reference in the book (`book/src/reference/`) cannot drift from the code:
//! every keyword each system kind accepts (read from its deserializer) is on the kind's page,
//! every keyword on a page is accepted, each page states the kind's phases as the code
//! schedules them, and the values page lists every cell property under its output name.

use std::collections::BTreeSet;

use grist::euler::Property;
use grist::scenario::Kinds;
use serde::de::{self, DeserializeOwned, Deserializer, Visitor};

/// The keywords the keyword struct `T` accepts.
fn keywords<T: DeserializeOwned>() -> BTreeSet<String> {
    grist::scenario::kinds::struct_keywords::<T>()
        .expect("a keyword struct")
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// A deserializer for an enum of keyword structs: lists the variants, or, given one, records
/// the field list of that variant.
struct EnumProbe<'a> {
    variant: Option<&'static str>,
    variants: &'a mut Option<&'static [&'static str]>,
    fields: &'a mut Option<&'static [&'static str]>,
}

impl<'de> Deserializer<'de> for EnumProbe<'_> {
    type Error = de::value::Error;
    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("not an enum"))
    }
    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        *self.variants = Some(variants);
        match self.variant {
            None => Err(de::Error::custom("listed")),
            Some(v) => visitor.visit_enum(Variant(v, self.fields)),
        }
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 u8 u16 u32 u64 f32 f64 char str string bytes byte_buf option unit
        unit_struct newtype_struct seq tuple tuple_struct map struct identifier ignored_any
    }
}

/// The chosen variant of an [`EnumProbe`].
struct Variant<'a>(&'static str, &'a mut Option<&'static [&'static str]>);

impl<'de> de::EnumAccess<'de> for Variant<'_> {
    type Error = de::value::Error;
    type Variant = Self;
    fn variant_seed<S: de::DeserializeSeed<'de>>(
        self,
        seed: S,
    ) -> Result<(S::Value, Self), Self::Error> {
        use serde::de::IntoDeserializer;
        let name = seed.deserialize(self.0.into_deserializer())?;
        Ok((name, self))
    }
}

impl<'de> de::VariantAccess<'de> for Variant<'_> {
    type Error = de::value::Error;
    fn unit_variant(self) -> Result<(), Self::Error> {
        *self.1 = Some(&[]);
        Ok(())
    }
    fn newtype_variant_seed<S: de::DeserializeSeed<'de>>(
        self,
        _: S,
    ) -> Result<S::Value, Self::Error> {
        Err(de::Error::custom("newtype variant"))
    }
    fn tuple_variant<V: Visitor<'de>>(self, _: usize, _: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("tuple variant"))
    }
    fn struct_variant<V: Visitor<'de>>(
        self,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Self::Error> {
        *self.1 = Some(fields);
        Err(de::Error::custom("probed"))
    }
}

/// Each variant of the enum `T` of keyword structs with the keywords it accepts.
fn variant_keywords<T: DeserializeOwned>() -> Vec<(String, BTreeSet<String>)> {
    let (mut variants, mut fields) = (None, None);
    let _ = T::deserialize(EnumProbe {
        variant: None,
        variants: &mut variants,
        fields: &mut fields,
    });
    variants
        .expect("an enum")
        .iter()
        .map(|&v| {
            let (mut all, mut fields) = (None, None);
            let _ = T::deserialize(EnumProbe {
                variant: Some(v),
                variants: &mut all,
                fields: &mut fields,
            });
            let fields = fields.unwrap_or_else(|| panic!("variant {v}: not a keyword struct"));
            (v.to_owned(), fields.iter().map(|s| s.to_string()).collect())
        })
        .collect()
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
    let kinds = Kinds::bundled();
    assert_eq!(
        kinds.names(),
        [
            "Gravity",
            "Contacts",
            "Remove",
            "Inventory",
            "DumpParticles",
            "DumpMesh",
            "EulerAverage",
            "TemporalAverage",
            "SteadyState",
            "DumpEuler",
            "AddForceSteadyState",
            "Mixing",
            "Residence",
            "Restart"
        ],
        "a system kind was added: give it a page and a line here"
    );
    let index = book("reference/index.md");
    let summary = book("SUMMARY.md");
    for kind in kinds.names() {
        let page = book(&format!("reference/{kind}.md"));
        let problems = kinds.page_problems(kind, &page);
        assert!(problems.is_empty(), "{problems:#?}");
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
    let out = std::env::temp_dir().join(format!("grist_reference_{}", std::process::id()));
    for file in files {
        let loaded = grist::scenario::load(&file, Some(&out))
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let sim = loaded
            .build(1)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        for def in &loaded.plan.scenario.systems {
            // The phases the simulation built for this entry, in run order.
            let id = def.spec().id();
            let mut phases: Vec<String> = Vec::new();
            for slot in sim.schedule() {
                let this = slot.plugin.kind == def.kind() && slot.plugin.id.as_deref() == id;
                let phase = format!("`{}`", slot.phase);
                if this && phases.last() != Some(&phase) {
                    phases.push(phase);
                }
            }
            // A kind without systems in the step (the run acts for it) says so.
            let line = match phases.is_empty() {
                true => "**Phases:** none".to_owned(),
                false => format!("**Phases:** {}", phases.join(", ")),
            };
            let page = book(&format!("reference/{}.md", def.kind()));
            // A kind whose phases depend on its keywords has one line per case, the case in
            // parentheses.
            let stated = page
                .lines()
                .any(|l| l == line || l.starts_with(&format!("{line} (")));
            assert!(stated, "{}: expected {line}", def.kind());
            seen.insert(def.kind().to_owned());
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    let kinds = Kinds::bundled();
    let all: BTreeSet<String> = kinds.names().into_iter().map(String::from).collect();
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

#[test]
fn the_stages_page_has_every_stage_with_exactly_its_keywords() {
    let page = book("reference/stages.md");
    let sections: Vec<(&str, &str)> = page
        .split("\n## `")
        .skip(1)
        .map(|s| s.split_once("`\n").expect("a `## `Stage`` heading"))
        .collect();
    let stages = variant_keywords::<grist::scenario::stage::Stage>();
    assert!(stages.len() >= 6, "{stages:?}");
    let documented: Vec<&str> = sections.iter().map(|s| s.0).collect();
    let accepted: Vec<&str> = stages.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(
        documented, accepted,
        "stages on the page, in the code's order"
    );
    for ((name, body), (_, keywords)) in sections.iter().zip(&stages) {
        assert_eq!(&table_names(body), keywords, "stage {name}");
    }
}

/// The tables of a page by their `` ## `name` `` or `` ### `name` `` heading.
fn sections(page: &str) -> Vec<(String, BTreeSet<String>)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for line in page.lines() {
        let name = line
            .strip_prefix("### `")
            .or_else(|| line.strip_prefix("## `"))
            .and_then(|l| l.strip_suffix('`'));
        match (name, out.last_mut()) {
            (Some(n), _) => out.push((n.to_owned(), String::new())),
            (None, Some((_, body))) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, None) => {}
        }
    }
    out.into_iter()
        .map(|(n, body)| (n, table_names(&body)))
        .collect()
}

#[test]
fn the_scenario_page_has_every_top_level_wall_and_insertion_keyword() {
    use grist::scenario::schema::{DomainDef, InsertDef, Scenario, WallDef};
    let mut expected = vec![
        ("Scenario".to_owned(), keywords::<Scenario>()),
        ("domain".to_owned(), keywords::<DomainDef>()),
        ("material".to_owned(), keywords::<grist::dem::Material>()),
    ];
    expected.extend(variant_keywords::<WallDef>());
    expected.extend(variant_keywords::<InsertDef>());
    let page = book("reference/scenario.md");
    assert_eq!(sections(&page), expected);
}

/// The schedule the tutorial shows is the one `settle.ron` builds.
#[test]
fn the_first_run_shows_the_schedule_the_simulation_builds() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("grist_first_run_{}", std::process::id()));
    let loaded = grist::scenario::load(&root.join("assets/scenarios/settle.ron"), Some(&out))
        .expect("settle.ron loads");
    let sim = loaded.build(1).expect("settle.ron builds");
    let _ = std::fs::remove_dir_all(&out);
    let table = grist::core::schedule_table(sim.schedule());
    let page = book("first_run.md");
    assert!(
        page.contains(&format!("```text\n{table}```")),
        "first_run.md must show:\n{table}"
    );
}
