//! JSON encoding that refuses non-finite numbers.
//!
//! serde_json writes NaN and infinities as `null`, which a reader cannot tell from a missing
//! value and then fails to read as a number. The spec a session opens with ([`check`]) and the
//! dicts the Python module builds from the engine's values (spec, reset info) go through here:
//! a non-finite float anywhere in the value is an error naming its path (e.g.
//! `[0].disturbance_at_start[1]`), never a `null`.

use serde::ser::{self, Serialize};
use std::fmt::{self, Display};

/// A non-finite float (or an encoder failure), with the path of the value.
#[derive(Debug)]
pub struct NonFinite(pub String);

impl Display for NonFinite {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NonFinite {}

impl ser::Error for NonFinite {
    fn custom<T: Display>(msg: T) -> Self {
        NonFinite(msg.to_string())
    }
}

/// `value` as JSON, or the path of its first non-finite float.
pub fn to_vec<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, NonFinite> {
    let mut out = Vec::new();
    to_writer(&mut out, value)?;
    Ok(out)
}

/// Appends `value` as JSON to `out`, or names the path of its first non-finite float.
pub fn to_writer<T: Serialize + ?Sized>(out: &mut Vec<u8>, value: &T) -> Result<(), NonFinite> {
    check(value)?;
    serde_json::to_writer(out, value).map_err(|e| NonFinite(e.to_string()))
}

/// `Ok` when every float in `value` is finite; else names the first one that is not.
pub fn check<T: Serialize + ?Sized>(value: &T) -> Result<(), NonFinite> {
    value.serialize(&mut Checker { path: Vec::new(), counters: Vec::new() })
}

#[derive(Debug, Clone, Copy)]
enum Seg {
    Field(&'static str),
    Index(usize),
    Entry,
}

struct Checker {
    path: Vec<Seg>,
    counters: Vec<usize>,
}

impl Checker {
    fn float(&self, v: f64) -> Result<(), NonFinite> {
        if v.is_finite() {
            return Ok(());
        }
        let mut p = String::new();
        for s in &self.path {
            match s {
                Seg::Field(n) => {
                    if !p.is_empty() {
                        p.push('.');
                    }
                    p.push_str(n);
                }
                Seg::Index(i) => p.push_str(&format!("[{i}]")),
                Seg::Entry => p.push_str("[..]"),
            }
        }
        let at = if p.is_empty() { String::new() } else { format!(" at {p}") };
        Err(NonFinite(format!("non-finite value {v}{at}")))
    }

    fn nested<T: Serialize + ?Sized>(&mut self, seg: Seg, v: &T) -> Result<(), NonFinite> {
        self.path.push(seg);
        v.serialize(&mut *self)?;
        self.path.pop();
        Ok(())
    }

    fn element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), NonFinite> {
        let i = self.counters.last_mut().map_or(0, |c| {
            *c += 1;
            *c - 1
        });
        self.nested(Seg::Index(i), v)
    }
}

type R = Result<(), NonFinite>;

impl ser::Serializer for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = Self;
    type SerializeMap = Self;
    type SerializeStruct = Self;
    type SerializeStructVariant = Self;

    fn serialize_bool(self, _: bool) -> R {
        Ok(())
    }
    fn serialize_i8(self, _: i8) -> R {
        Ok(())
    }
    fn serialize_i16(self, _: i16) -> R {
        Ok(())
    }
    fn serialize_i32(self, _: i32) -> R {
        Ok(())
    }
    fn serialize_i64(self, _: i64) -> R {
        Ok(())
    }
    fn serialize_i128(self, _: i128) -> R {
        Ok(())
    }
    fn serialize_u8(self, _: u8) -> R {
        Ok(())
    }
    fn serialize_u16(self, _: u16) -> R {
        Ok(())
    }
    fn serialize_u32(self, _: u32) -> R {
        Ok(())
    }
    fn serialize_u64(self, _: u64) -> R {
        Ok(())
    }
    fn serialize_u128(self, _: u128) -> R {
        Ok(())
    }
    fn serialize_f32(self, v: f32) -> R {
        self.float(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> R {
        self.float(v)
    }
    fn serialize_char(self, _: char) -> R {
        Ok(())
    }
    fn serialize_str(self, _: &str) -> R {
        Ok(())
    }
    fn serialize_bytes(self, _: &[u8]) -> R {
        Ok(())
    }
    fn serialize_none(self) -> R {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> R {
        v.serialize(self)
    }
    fn serialize_unit(self) -> R {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> R {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> R {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> R {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> R {
        self.nested(Seg::Field(variant), v)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self, NonFinite> {
        self.counters.push(0);
        Ok(self)
    }
    fn serialize_tuple(self, _: usize) -> Result<Self, NonFinite> {
        self.counters.push(0);
        Ok(self)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self, NonFinite> {
        self.counters.push(0);
        Ok(self)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Self, NonFinite> {
        self.path.push(Seg::Field(variant));
        self.counters.push(0);
        Ok(self)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self, NonFinite> {
        Ok(self)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, NonFinite> {
        Ok(self)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Self, NonFinite> {
        self.path.push(Seg::Field(variant));
        Ok(self)
    }
}

impl ser::SerializeSeq for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.element(v)
    }
    fn end(self) -> R {
        self.counters.pop();
        Ok(())
    }
}

impl ser::SerializeTuple for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.element(v)
    }
    fn end(self) -> R {
        self.counters.pop();
        Ok(())
    }
}

impl ser::SerializeTupleStruct for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.element(v)
    }
    fn end(self) -> R {
        self.counters.pop();
        Ok(())
    }
}

impl ser::SerializeTupleVariant for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.element(v)
    }
    fn end(self) -> R {
        self.counters.pop();
        self.path.pop();
        Ok(())
    }
}

impl ser::SerializeMap for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _: &T) -> R {
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> R {
        self.nested(Seg::Entry, v)
    }
    fn end(self) -> R {
        Ok(())
    }
}

impl ser::SerializeStruct for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> R {
        self.nested(Seg::Field(key), v)
    }
    fn end(self) -> R {
        Ok(())
    }
}

impl ser::SerializeStructVariant for &mut Checker {
    type Ok = ();
    type Error = NonFinite;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> R {
        self.nested(Seg::Field(key), v)
    }
    fn end(self) -> R {
        self.path.pop();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;

    #[derive(Serialize)]
    struct M {
        a: f64,
        b: Vec<[f32; 2]>,
        c: Option<f64>,
    }

    #[test]
    fn non_finite_values_are_named_not_nulled() {
        let ok = M { a: 1.0, b: vec![[0.0, 1.0]], c: None };
        assert_eq!(to_vec(&ok).unwrap(), serde_json::to_vec(&ok).unwrap());
        let e = to_vec(&vec![ok, M { a: 0.0, b: vec![[0.0, 0.0], [1.0, f32::NAN]], c: Some(1.0) }]).unwrap_err();
        assert_eq!(e.0, "non-finite value NaN at [1].b[1][1]");
        let e = to_vec(&M { a: f64::INFINITY, b: vec![], c: None }).unwrap_err();
        assert!(e.0.contains("inf at a"), "{e}");
        let e = to_vec(&serde_json::json!({"x": [1.0]})).map(|_| ());
        assert!(e.is_ok());
    }

    #[test]
    fn floats_read_back_bit_exact() {
        // reset info reaches Python as this JSON; serde_json's default float parser is off by
        // one ulp for these (seen on the paper suite), its float_roundtrip feature is exact
        for x in [0.10014397440675117_f64, 0.10000008379682615, 1.3552527156068805e-20, f64::MIN_POSITIVE] {
            let back: f64 = serde_json::from_slice(&to_vec(&x).unwrap()).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:e}");
        }
    }
}
