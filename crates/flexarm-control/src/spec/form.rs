//! The scenario form of [`ControllerSpec`](super::ControllerSpec): a struct variant named after the
//! controller, holding its config's fields and, beside them, the scalar (`precision`) and, for the
//! four controllers that accepted it there, the older place of `ik_seed`:
//! `Adaptive(slow: ..., forgetting: ..., precision: F64)`.
//!
//! Written by hand (about 150 lines) so that each config is the one serde type of its fields: the
//! derived form of an enum of newtype variants would need a second pair of parentheses in every
//! file, `Adaptive((slow: ...))`, and `#[serde(flatten)]` goes through a map that RON reads
//! differently. Deserialisation streams: the config's own derived visitor reads the variant's
//! fields, with `precision` and `ik_seed` taken out on the way ([`Common`]); serialisation hands
//! the config's `serialize_struct` to the serializer's `serialize_struct_variant` ([`AsVariant`]).

use super::{ControllerConfig, Precision};
use serde::de::value::{MapAccessDeserializer, StringDeserializer};
use serde::de::{DeserializeSeed, IntoDeserializer, MapAccess, VariantAccess, Visitor};
use serde::ser::{Impossible, SerializeStruct, SerializeStructVariant};
use serde::{Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;

/// The fields every variant carries beside its config.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Common {
    pub precision: Precision,
    pub ik_seed: Vec<f64>,
}

/// Reads one struct variant into `C` and the [`Common`] fields.
pub(super) fn struct_variant<'de, C: ControllerConfig, A: VariantAccess<'de>>(
    variant: A,
) -> Result<(C, Common), A::Error> {
    variant.struct_variant(&[], Body::<C>(PhantomData))
}

struct Body<C>(PhantomData<C>);

impl<'de, C: ControllerConfig> Visitor<'de> for Body<C> {
    type Value = (C, Common);

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a controller's fields")
    }

    fn visit_map<M: MapAccess<'de>>(self, map: M) -> Result<(C, Common), M::Error> {
        let mut common = Common::default();
        let mut seen = (false, false);
        let filtered = TakeCommon { map, common: &mut common, seen: &mut seen, legacy_ik_seed: C::LEGACY_IK_SEED };
        let config = C::deserialize(MapAccessDeserializer::new(filtered))?;
        Ok((config, common))
    }
}

/// A variant's fields with `precision` (and, where accepted, `ik_seed`) taken out.
struct TakeCommon<'a, M> {
    map: M,
    common: &'a mut Common,
    seen: &'a mut (bool, bool),
    legacy_ik_seed: bool,
}

impl<'de, M: MapAccess<'de>> MapAccess<'de> for TakeCommon<'_, M> {
    type Error = M::Error;

    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, M::Error> {
        use serde::de::Error as _;
        loop {
            let Some(key) = self.map.next_key::<String>()? else { return Ok(None) };
            match key.as_str() {
                "precision" => {
                    if std::mem::replace(&mut self.seen.0, true) {
                        return Err(M::Error::duplicate_field("precision"));
                    }
                    self.common.precision = self.map.next_value()?;
                }
                "ik_seed" if self.legacy_ik_seed => {
                    if std::mem::replace(&mut self.seen.1, true) {
                        return Err(M::Error::duplicate_field("ik_seed"));
                    }
                    self.common.ik_seed = self.map.next_value()?;
                }
                _ => {
                    let key: StringDeserializer<M::Error> = key.into_deserializer();
                    return seed.deserialize(key).map(Some);
                }
            }
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, M::Error> {
        self.map.next_value_seed(seed)
    }
}

/// Writes `config` as the struct variant `variant` (index `index`) with the [`Common`] fields after
/// its own: `precision` unless it is the default, `ik_seed` unless empty.
pub(super) fn serialize<C: ControllerConfig, S: Serializer>(
    config: &C,
    index: u32,
    variant: &'static str,
    common: &Common,
    s: S,
) -> Result<S::Ok, S::Error> {
    config.serialize(AsVariant { s, index, variant, common })
}

/// A serializer that accepts one struct and writes it as a struct variant of `ControllerSpec`.
struct AsVariant<'a, S> {
    s: S,
    index: u32,
    variant: &'static str,
    common: &'a Common,
}

/// The struct variant being written, and the common fields still to write.
struct Fields<'a, V> {
    v: V,
    common: &'a Common,
}

impl<V: SerializeStructVariant> SerializeStruct for Fields<'_, V> {
    type Ok = V::Ok;
    type Error = V::Error;

    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), V::Error> {
        self.v.serialize_field(key, value)
    }

    fn skip_field(&mut self, key: &'static str) -> Result<(), V::Error> {
        self.v.skip_field(key)
    }

    fn end(mut self) -> Result<V::Ok, V::Error> {
        if !self.common.ik_seed.is_empty() {
            self.v.serialize_field("ik_seed", &self.common.ik_seed)?;
        }
        if self.common.precision != Precision::default() {
            self.v.serialize_field("precision", &self.common.precision)?;
        }
        self.v.end()
    }
}

fn not_a_struct<E: serde::ser::Error>() -> E {
    E::custom("a controller config serialises as a struct")
}

/// Every form but a struct is refused (a config is a struct by construction).
macro_rules! refuse {
    ($($f:ident($($t:ty),*)),* $(,)?) => {
        $(fn $f(self, $(_: $t),*) -> Result<S::Ok, S::Error> { Err(not_a_struct()) })*
    };
}

impl<'a, S: Serializer> Serializer for AsVariant<'a, S> {
    type Ok = S::Ok;
    type Error = S::Error;
    type SerializeSeq = Impossible<S::Ok, S::Error>;
    type SerializeTuple = Impossible<S::Ok, S::Error>;
    type SerializeTupleStruct = Impossible<S::Ok, S::Error>;
    type SerializeTupleVariant = Impossible<S::Ok, S::Error>;
    type SerializeMap = Impossible<S::Ok, S::Error>;
    type SerializeStruct = Fields<'a, S::SerializeStructVariant>;
    type SerializeStructVariant = Impossible<S::Ok, S::Error>;

    refuse!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_f32(f32),
        serialize_f64(f64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
        serialize_none(),
        serialize_unit(),
        serialize_unit_struct(&'static str),
        serialize_unit_variant(&'static str, u32, &'static str),
    );

    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<S::Ok, S::Error> {
        Err(not_a_struct())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, value: &T) -> Result<S::Ok, S::Error> {
        // A transparent wrapper of a config (serde(transparent) serialises its field directly).
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<S::Ok, S::Error> {
        Err(not_a_struct())
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, S::Error> {
        Err(not_a_struct())
    }
    fn serialize_tuple(self, _: usize) -> Result<Self::SerializeTuple, S::Error> {
        Err(not_a_struct())
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, S::Error> {
        Err(not_a_struct())
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, S::Error> {
        Err(not_a_struct())
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, S::Error> {
        Err(not_a_struct())
    }
    fn serialize_struct(self, _: &'static str, len: usize) -> Result<Self::SerializeStruct, S::Error> {
        let v = self.s.serialize_struct_variant("ControllerSpec", self.index, self.variant, len + 2)?;
        Ok(Fields { v, common: self.common })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, S::Error> {
        Err(not_a_struct())
    }
}
