//! The open registry of system kinds: what a scenario's `systems: [...]` may hold.
//!
//! A kind is registered with its RON name and its keyword struct (serde, with
//! `deny_unknown_fields`); the struct's [`SystemKind`] implementation validates it and builds
//! its plugin. The bundled kinds ([`Kinds::bundled`]) register through the same path as a
//! library user's:
//!
//! ```no_run
//! # use grist_scenario::{Kinds, SystemKind, compile::Context};
//! # use std::sync::Arc;
//! #[derive(Clone, Debug, serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct DragDef { id: Option<String>, gamma: f64 }
//! impl SystemKind for DragDef {
//!     fn id(&self) -> Option<&str> { self.id.as_deref() }
//!     fn plugin(&self, at: &str, cx: &mut Context) -> Option<Arc<dyn grist_core::SimPlugin>> {
//!         # None
//!     }
//! }
//! let kinds = Kinds::bundled().with::<DragDef>("Drag")?;
//! let scenario = grist_scenario::load_with("drum_drag.ron".as_ref(), None, &kinds)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Parsing is in two passes. The scenario is first read with each entry's kind name only
//! (its keywords skipped); then each entry's text is read again as its kind's keyword struct,
//! in place in the file (everything else blanked), so that its errors are `ron`'s own with
//! the file's `line:column`.

use std::{fmt, sync::Arc};

use serde::de::{self, DeserializeOwned, Deserializer, IgnoredAny, Visitor};

use crate::systems::{SystemDef, SystemKind};

/// Reads one entry's text (the rest of the file blanked) as a kind's keyword struct.
type ParseFn = fn(&str) -> Result<Arc<dyn SystemKind>, ron::error::SpannedError>;

/// One registered kind.
#[derive(Clone)]
struct Kind {
    /// Its RON name (`Gravity`).
    name: String,
    /// Reads its keyword struct.
    parse: ParseFn,
    /// The keywords its struct accepts, in declaration order.
    keywords: &'static [&'static str],
}

/// The system kinds a scenario may use, by RON name, in registration order.
#[derive(Clone)]
pub struct Kinds {
    list: Arc<Vec<Kind>>,
}

impl fmt::Debug for Kinds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl Default for Kinds {
    fn default() -> Self {
        Self::bundled()
    }
}

/// A kind registered twice, or a keyword type that is not a keyword struct.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KindError {
    /// The name is taken.
    #[error("system kind `{0}` is already registered")]
    Duplicate(String),
    /// The name is not a RON identifier.
    #[error(
        "system kind name `{0}` is not an identifier (letters, digits and `_`, not first a digit)"
    )]
    BadName(String),
    /// The type does not deserialize as a struct with named fields.
    #[error("system kind `{0}`: its keyword type must be a struct with named fields")]
    NotKeywords(String),
}

impl Kinds {
    /// No kinds at all.
    pub fn empty() -> Self {
        Self {
            list: Arc::new(Vec::new()),
        }
    }

    /// The kinds Grist bundles (`Gravity`, `Contacts`, ... `Restart`).
    pub fn bundled() -> Self {
        crate::systems::bundled(Self::empty())
    }

    /// These kinds and the kind `name`, whose keywords are the struct `T`.
    pub fn with<T>(mut self, name: &str) -> Result<Self, KindError>
    where
        T: SystemKind + DeserializeOwned + 'static,
    {
        let ident = name.chars().all(|c| c.is_alphanumeric() || c == '_')
            && name.starts_with(|c: char| c.is_alphabetic() || c == '_');
        if !ident {
            return Err(KindError::BadName(name.to_owned()));
        }
        if self.get(name).is_some() {
            return Err(KindError::Duplicate(name.to_owned()));
        }
        let keywords = struct_keywords::<T>().ok_or_else(|| KindError::NotKeywords(name.into()))?;
        Arc::make_mut(&mut self.list).push(Kind {
            name: name.to_owned(),
            parse: parse_as::<T>,
            keywords,
        });
        Ok(self)
    }

    /// Every kind's name, in registration order.
    pub fn names(&self) -> Vec<&str> {
        self.list.iter().map(|k| k.name.as_str()).collect()
    }

    /// The keywords the kind `name` accepts, in declaration order; `None` for an unknown
    /// kind.
    pub fn keywords(&self, name: &str) -> Option<&'static [&'static str]> {
        self.get(name).map(|k| k.keywords)
    }

    /// What is wrong with `page`, the reference page (Markdown) of the kind `name`: it must be
    /// titled `` # `Name` `` and the first column of its tables (rows `` | `keyword` | ``)
    /// must list exactly the keywords the kind accepts. Empty when the page is right.
    pub fn page_problems(&self, name: &str, page: &str) -> Vec<String> {
        let Some(accepted) = self.keywords(name) else {
            return vec![format!("`{name}` is not a registered kind")];
        };
        let mut problems = Vec::new();
        if !page.starts_with(&format!("# `{name}`\n")) {
            problems.push(format!("{name}: the page's title must be `# `{name}``"));
        }
        let documented: std::collections::BTreeSet<&str> = page
            .lines()
            .filter_map(|l| l.strip_prefix("| `"))
            .filter_map(|l| l.split_once('`'))
            .map(|(keyword, _)| keyword)
            .collect();
        let accepted: std::collections::BTreeSet<&str> = accepted.iter().copied().collect();
        let missing: Vec<_> = accepted.difference(&documented).collect();
        let unknown: Vec<_> = documented.difference(&accepted).collect();
        if !missing.is_empty() {
            problems.push(format!(
                "{name}: keywords missing from its page: {missing:?}"
            ));
        }
        if !unknown.is_empty() {
            problems.push(format!("{name}: on its page but not accepted: {unknown:?}"));
        }
        problems
    }

    fn get(&self, name: &str) -> Option<&Kind> {
        self.list.iter().find(|k| k.name == name)
    }

    /// The entry of kind `name` whose text is `blanked` (the scenario with every other
    /// character replaced by a blank); a message naming the registered kinds for an unknown
    /// kind.
    pub(crate) fn parse(&self, name: &str, blanked: &str) -> Result<SystemDef, EntryError> {
        let Some(kind) = self.get(name) else {
            return Err(EntryError::Unknown(format!(
                "unknown system kind `{name}`; the registered kinds are {}",
                self.names().join(", ")
            )));
        };
        let def = (kind.parse)(blanked).map_err(EntryError::Ron)?;
        Ok(SystemDef::new(kind.name.clone(), def))
    }
}

/// Why an entry could not be read.
pub(crate) enum EntryError {
    /// Its kind is not registered.
    Unknown(String),
    /// Its keywords do not fit its struct.
    Ron(ron::error::SpannedError),
}

/// [`ParseFn`] for the keyword struct `T`.
fn parse_as<T: SystemKind + DeserializeOwned + 'static>(
    text: &str,
) -> Result<Arc<dyn SystemKind>, ron::error::SpannedError> {
    let Entry(def) = crate::ron_options().from_str::<Entry<T>>(text)?;
    Ok(Arc::new(def))
}

/// A variant of any name wrapping the keyword struct `T`: `Name(key: value, ...)`.
struct Entry<T>(T);

impl<'de, T: DeserializeOwned> de::Deserialize<'de> for Entry<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: DeserializeOwned> Visitor<'de> for V<T> {
            type Value = Entry<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a system, `Kind(key: value, ...)`")
            }
            fn visit_enum<A: de::EnumAccess<'de>>(self, a: A) -> Result<Self::Value, A::Error> {
                use de::VariantAccess;
                let (_, rest): (Ident, _) = a.variant()?;
                rest.newtype_variant::<T>().map(Entry)
            }
        }
        d.deserialize_enum("SystemDef", &[], V(std::marker::PhantomData))
    }
}

/// The first pass's view of an entry: its kind's name, its keywords skipped.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct KindName(pub String);

impl<'de> de::Deserialize<'de> for KindName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = KindName;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a system, `Kind(key: value, ...)`")
            }
            fn visit_enum<A: de::EnumAccess<'de>>(self, a: A) -> Result<Self::Value, A::Error> {
                use de::VariantAccess;
                let (Ident(name), rest) = a.variant()?;
                rest.newtype_variant::<IgnoredAny>()?;
                Ok(KindName(name))
            }
        }
        d.deserialize_enum("SystemDef", &[], V)
    }
}

/// A variant's name, read as the identifier it is.
struct Ident(String);

impl<'de> de::Deserialize<'de> for Ident {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Ident;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a system kind's name")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Ident, E> {
                Ok(Ident(v.to_owned()))
            }
        }
        d.deserialize_identifier(V)
    }
}

/// `text` with every character outside `keep` (byte offsets) blanked, line breaks kept: the
/// same `line:column` for what is kept.
pub(crate) fn blank_outside(text: &str, keep: std::ops::Range<usize>) -> String {
    text.char_indices()
        .map(|(k, c)| {
            if keep.contains(&k) || c == '\n' {
                c
            } else {
                ' '
            }
        })
        .collect()
}

/// The keywords (field list) the struct `T`'s `Deserialize` asks for, in declaration order;
/// `None` when `T` is not a struct with named fields. What reference checks compare a page
/// with.
pub fn struct_keywords<T: DeserializeOwned>() -> Option<&'static [&'static str]> {
    let mut fields = None;
    let _ = T::deserialize(FieldProbe(&mut fields));
    fields
}

/// A deserializer that records the field list a struct's `Deserialize` asks for, then stops.
struct FieldProbe<'a>(&'a mut Option<&'static [&'static str]>);

impl<'de> Deserializer<'de> for FieldProbe<'_> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_names_are_unique_and_all_have_keywords() {
        let kinds = Kinds::bundled();
        let names = kinds.names();
        let unique: std::collections::BTreeSet<_> = names.iter().collect();
        assert_eq!(unique.len(), names.len());
        assert!(names.len() >= 11);
        for n in names {
            assert!(kinds.keywords(n).is_some_and(|k| !k.is_empty()), "{n}");
        }
    }

    #[test]
    fn a_name_is_registered_once_and_must_be_an_identifier() {
        let kinds = Kinds::bundled();
        let again = kinds.clone().with::<crate::systems::GravityDef>("Gravity");
        assert_eq!(again.err(), Some(KindError::Duplicate("Gravity".into())));
        let bad = kinds.with::<crate::systems::GravityDef>("Two words");
        assert_eq!(bad.err(), Some(KindError::BadName("Two words".into())));
    }

    #[test]
    fn blanking_keeps_positions() {
        let text = "a(\n  é: 1,\n  b: 2)";
        let k = text.find("b: 2").unwrap();
        let blanked = blank_outside(text, k..k + 4);
        assert_eq!(blanked.lines().count(), text.lines().count());
        assert_eq!(blanked.lines().nth(2), Some("  b: 2 "));
        assert_eq!(blanked.lines().nth(1).map(|l| l.chars().count()), Some(7));
    }
}
