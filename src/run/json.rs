//! The JSON files of a result folder (manifest, checkpoint, accumulators), written only when
//! every number in them is finite: serde_json would silently write NaN and ±inf as `null`,
//! which no reader can take back. `finite_check` walks the value before it is written and
//! names the first field that is not finite. The checkpoint is written sealed: it carries the
//! SHA-256 of its own content (`write_sealed`, `read_sealed`).

use crate::error::InputError;
use crate::run::integrity::hex;
use crate::run::output::write_atomic;
use anyhow::{Context, Result};
use serde::ser::{self, Serialize};
use sha2::{Digest, Sha256};
use std::fmt;
use std::path::Path;

/// Writes `value` to `path` (through a temporary name) after checking that it is finite.
pub fn write_json<T: Serialize>(path: &Path, value: &T, pretty: bool) -> Result<()> {
    finite_check(value).with_context(|| format!("refusing to write {}", path.display()))?;
    write_atomic(path, |w| {
        if pretty {
            serde_json::to_writer_pretty(w, value)?;
        } else {
            serde_json::to_writer(w, value)?;
        }
        Ok(())
    })
}

pub fn read_json<T: for<'de> serde::Deserialize<'de>>(path: &Path) -> Result<T> {
    parse(path, &state_text(path)?)
}

/// The text of a state file, bounded (`crate::read`).
fn state_text(path: &Path) -> Result<String> {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    Ok(crate::read::text(path, crate::read::STATE_BYTES, &name)?)
}

fn parse<'a, T: serde::Deserialize<'a>>(path: &Path, text: &'a str) -> Result<T> {
    serde_json::from_str(text).map_err(|e| {
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        InputError::new(format!("{} is not a valid {name}: {e}", path.display())).into()
    })
}

/// A JSON file that carries the SHA-256 of its own content, so that any edit is refused.
#[derive(serde::Deserialize)]
struct Sealed<'a> {
    #[serde(borrow)]
    content: &'a serde_json::value::RawValue,
    sha256: String,
}

/// Writes `value` (checked finite) as `{"content": VALUE, "sha256": "…"}`, the hash of
/// VALUE's bytes as written: streamed, so no copy of a large value is made.
pub fn write_sealed<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    finite_check(value).with_context(|| format!("refusing to write {}", path.display()))?;
    write_atomic(path, |w| {
        w.write_all(b"{\"content\":")?;
        let mut tee = Hashing { inner: &mut *w, hasher: Sha256::new() };
        serde_json::to_writer(&mut tee, value)?;
        let digest = hex(tee.hasher.finalize());
        write!(w, ",\"sha256\":\"{digest}\"}}")?;
        Ok(())
    })
}

/// Reads a file `write_sealed` wrote, refusing it (exit 2) when its content is not what was
/// written.
pub fn read_sealed<T: for<'de> serde::Deserialize<'de>>(path: &Path) -> Result<T> {
    let text = state_text(path)?;
    let sealed: Sealed = parse(path, &text)?;
    if hex(Sha256::digest(sealed.content.get().as_bytes())) != sealed.sha256 {
        return Err(InputError::new(format!(
            "{} changed after it was written (its content does not hash to its recorded SHA-256); start over with --force",
            path.display()
        ))
        .into());
    }
    parse(path, sealed.content.get())
}

/// Passes bytes on and hashes them.
struct Hashing<'a> {
    inner: &'a mut dyn std::io::Write,
    hasher: Sha256,
}

impl std::io::Write for Hashing<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let k = self.inner.write(buf)?;
        self.hasher.update(&buf[..k]);
        Ok(k)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Ok when every floating-point number in `value` is finite; else the path of the first one.
pub fn finite_check<T: Serialize + ?Sized>(value: &T) -> Result<(), NotFinite> {
    value.serialize(Check { path: &mut Vec::new() })
}

#[derive(Debug)]
pub struct NotFinite(String);

impl fmt::Display for NotFinite {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NotFinite {}

impl ser::Error for NotFinite {
    fn custom<M: fmt::Display>(msg: M) -> Self {
        NotFinite(msg.to_string())
    }
}

/// A serializer that writes nothing: it visits every value and fails on a non-finite float.
struct Check<'a> {
    path: &'a mut Vec<String>,
}

impl<'a> Check<'a> {
    fn part(self) -> Part<'a> {
        Part { path: self.path, index: 0 }
    }

    fn float(self, v: f64) -> Result<(), NotFinite> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(NotFinite(format!(
                "{} is {v}, not a finite number",
                if self.path.is_empty() { "the value".into() } else { self.path.join(".") }
            )))
        }
    }

    fn at<T: Serialize + ?Sized>(&mut self, key: String, value: &T) -> Result<(), NotFinite> {
        self.path.push(key);
        value.serialize(Check { path: self.path })?;
        self.path.pop();
        Ok(())
    }
}

/// The compound parts of `Check`: elements are numbered, fields named.
struct Part<'a> {
    path: &'a mut Vec<String>,
    index: usize,
}

impl Part<'_> {
    fn next<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), NotFinite> {
        let key = self.index.to_string();
        self.index += 1;
        Check { path: self.path }.at(key, value)
    }
}

macro_rules! accept {
    ($($f:ident($t:ty)),*) => { $(fn $f(self, _: $t) -> Result<(), NotFinite> { Ok(()) })* };
}

impl<'a> ser::Serializer for Check<'a> {
    type Ok = ();
    type Error = NotFinite;
    type SerializeSeq = Part<'a>;
    type SerializeTuple = Part<'a>;
    type SerializeTupleStruct = Part<'a>;
    type SerializeTupleVariant = Part<'a>;
    type SerializeMap = Part<'a>;
    type SerializeStruct = Part<'a>;
    type SerializeStructVariant = Part<'a>;

    accept!(serialize_bool(bool), serialize_i8(i8), serialize_i16(i16), serialize_i32(i32), serialize_i64(i64));
    accept!(serialize_u8(u8), serialize_u16(u16), serialize_u32(u32), serialize_u64(u64), serialize_char(char));
    accept!(serialize_str(&str), serialize_bytes(&[u8]), serialize_unit_struct(&'static str));

    fn serialize_f32(self, v: f32) -> Result<(), NotFinite> {
        self.float(v as f64)
    }
    fn serialize_f64(self, v: f64) -> Result<(), NotFinite> {
        self.float(v)
    }
    fn serialize_none(self) -> Result<(), NotFinite> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<(), NotFinite> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), NotFinite> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), NotFinite> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> Result<(), NotFinite> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        v: &T,
    ) -> Result<(), NotFinite> {
        v.serialize(self)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Part<'a>, NotFinite> {
        Ok(self.part())
    }
    fn serialize_tuple(self, _: usize) -> Result<Part<'a>, NotFinite> {
        Ok(self.part())
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Part<'a>, NotFinite> {
        Ok(self.part())
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Part<'a>, NotFinite> {
        Ok(self.part())
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Part<'a>, NotFinite> {
        Ok(self.part())
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Part<'a>, NotFinite> {
        Ok(self.part())
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Part<'a>, NotFinite> {
        Ok(self.part())
    }
}

macro_rules! elements {
    ($($t:ident::$f:ident),*) => {$(
        impl ser::$t for Part<'_> {
            type Ok = ();
            type Error = NotFinite;
            fn $f<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), NotFinite> {
                self.next(v)
            }
            fn end(self) -> Result<(), NotFinite> {
                Ok(())
            }
        }
    )*};
}
elements!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

macro_rules! fields {
    ($($t:ident),*) => {$(
        impl ser::$t for Part<'_> {
            type Ok = ();
            type Error = NotFinite;
            fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), NotFinite> {
                Check { path: self.path }.at(key.to_string(), v)
            }
            fn end(self) -> Result<(), NotFinite> {
                Ok(())
            }
        }
    )*};
}
fields!(SerializeStruct, SerializeStructVariant);

impl ser::SerializeMap for Part<'_> {
    type Ok = ();
    type Error = NotFinite;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _: &T) -> Result<(), NotFinite> {
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), NotFinite> {
        self.next(v)
    }
    fn end(self) -> Result<(), NotFinite> {
        Ok(())
    }
}
