//! Serde glue for the renderer's enums that the profile writes by name: each module here is a
//! `#[serde(with = "...")]` that writes the name the renderer already gives the value (its
//! command-line or kernel name) and reads it back by looking it up among the values, so the
//! names are spelt in one place only.

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serializer};

use crate::render::{Atomics, FilmAtomics, GeometryAccess, Stage};

/// Reads a string and turns it into a value with `parse`, naming the `expected` values on error.
fn parse_name<'de, D, T>(
    deserializer: D,
    parse: impl Fn(&str) -> Option<T>,
    expected: &'static str,
) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
{
    let text = String::deserialize(deserializer)?;
    parse(&text).ok_or_else(|| de::Error::invalid_value(de::Unexpected::Str(&text), &expected))
}

fn stage_named(name: &str) -> Option<Stage> {
    Stage::ALL.into_iter().find(|s| s.name() == name)
}

const FILMS: [FilmAtomics; 2] = [FilmAtomics::FixedPoint, FilmAtomics::Float];

/// A [`Stage`] by its kernel name ([`Stage::name`]).
pub mod stage {
    use super::*;

    pub fn serialize<S: Serializer>(stage: &Stage, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(stage.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Stage, D::Error> {
        parse_name(
            deserializer,
            stage_named,
            "a stage name such as closest_hit",
        )
    }
}

/// A map from [`Stage`] to anything, as a JSON object keyed by stage name, in pipeline order
/// (the order of `Stage`'s variants).
pub mod stage_map {
    use super::*;
    use serde::Serialize;

    pub fn serialize<S, V>(map: &BTreeMap<Stage, V>, serializer: S) -> Result<S::Ok, S::Error>
    where
        S: Serializer,
        V: Serialize,
    {
        let mut out = serializer.serialize_map(Some(map.len()))?;
        for (stage, value) in map {
            out.serialize_entry(stage.name(), value)?;
        }
        out.end()
    }

    pub fn deserialize<'de, D, V>(deserializer: D) -> Result<BTreeMap<Stage, V>, D::Error>
    where
        D: Deserializer<'de>,
        V: Deserialize<'de>,
    {
        struct StageMap<V>(std::marker::PhantomData<V>);

        impl<'de, V: Deserialize<'de>> Visitor<'de> for StageMap<V> {
            type Value = BTreeMap<Stage, V>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object keyed by stage name")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut access: A) -> Result<Self::Value, A::Error> {
                let mut map = BTreeMap::new();
                while let Some(name) = access.next_key::<String>()? {
                    let stage = stage_named(&name).ok_or_else(|| {
                        de::Error::invalid_value(de::Unexpected::Str(&name), &"a stage name")
                    })?;
                    if map.insert(stage, access.next_value()?).is_some() {
                        return Err(de::Error::custom(format!("stage {name} given twice")));
                    }
                }
                Ok(map)
            }
        }

        deserializer.deserialize_map(StageMap(std::marker::PhantomData))
    }
}

/// A [`FilmAtomics`] by its variant name (`FixedPoint`, `Float`).
pub mod film {
    use super::*;

    pub fn serialize<S: Serializer>(film: &FilmAtomics, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&format!("{film:?}"))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<FilmAtomics, D::Error> {
        parse_name(
            deserializer,
            |text| FILMS.into_iter().find(|f| format!("{f:?}") == text),
            "FixedPoint or Float",
        )
    }
}

/// A [`GeometryAccess`] by its command-line name.
pub mod geometry_access {
    use super::*;

    pub fn serialize<S: Serializer>(
        access: &GeometryAccess,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(access.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<GeometryAccess, D::Error> {
        parse_name(
            deserializer,
            GeometryAccess::parse,
            "auto, descriptor or address",
        )
    }
}

/// A [`GeometryAccess`] or `null`, by its command-line name.
pub mod geometry_access_opt {
    use super::*;

    pub fn serialize<S: Serializer>(
        access: &Option<GeometryAccess>,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        match access {
            Some(a) => serializer.serialize_some(a.name()),
            None => serializer.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Option<GeometryAccess>, D::Error> {
        Option::<String>::deserialize(deserializer)?
            .map(|text| {
                GeometryAccess::parse(&text).ok_or_else(|| {
                    de::Error::invalid_value(
                        de::Unexpected::Str(&text),
                        &"auto, descriptor or address",
                    )
                })
            })
            .transpose()
    }
}

/// An [`Atomics`] by its command-line name.
pub mod atomics {
    use super::*;

    pub fn serialize<S: Serializer>(atomics: &Atomics, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(atomics.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Atomics, D::Error> {
        parse_name(deserializer, Atomics::parse, "ray or workgroup")
    }
}

/// An [`Atomics`] or `null`, by its command-line name.
pub mod atomics_opt {
    use super::*;

    pub fn serialize<S: Serializer>(
        atomics: &Option<Atomics>,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        match atomics {
            Some(a) => serializer.serialize_some(a.name()),
            None => serializer.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Option<Atomics>, D::Error> {
        Option::<String>::deserialize(deserializer)?
            .map(|text| {
                Atomics::parse(&text).ok_or_else(|| {
                    de::Error::invalid_value(de::Unexpected::Str(&text), &"ray or workgroup")
                })
            })
            .transpose()
    }
}
