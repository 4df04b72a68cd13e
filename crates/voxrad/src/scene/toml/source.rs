//! The scene text being compiled, turning spans into `file:line: field: message`, and the
//! checks of single values that name their field.

use std::fmt::Display;
use std::ops::Range;
use std::path::Path;

use glam::DVec3;
use toml::Spanned;

use crate::base::check::{check_direction, check_point, to_rgb};
use crate::base::error::{Error, Result};

/// The scene text being compiled, for turning spans into `file:line: field: message`.
pub(super) struct Src<'a> {
    pub(super) file: &'a Path,
    pub(super) text: &'a str,
}

impl Src<'_> {
    pub(super) fn line_of(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        1 + self.text.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    }

    pub(super) fn err(&self, span: Range<usize>, field: &str, msg: impl Display) -> Error {
        Error::input(format!(
            "{}:{}: {field}: {msg}",
            self.file.display(),
            self.line_of(span.start)
        ))
    }

    pub(super) fn toml_error(&self, e: &toml::de::Error) -> Error {
        let line = e.span().map_or(1, |s| self.line_of(s.start));
        // The key path is only rendered when the error has no input attached.
        let mut bare = e.clone();
        bare.set_input(None);
        let rendered = bare.to_string();
        let keys = rendered
            .lines()
            .find_map(|l| l.strip_prefix("in `")?.strip_suffix('`'));
        let keys = keys.map(|k| self.index_array_key(k, line));
        let file = self.file.display();
        let msg = e.message();
        Error::input(match keys {
            Some(keys) => format!("{file}:{line}: {keys}: {msg}"),
            None => format!("{file}:{line}: {msg}"),
        })
    }

    /// toml's key paths omit array indices: turn `objects.material` into
    /// `objects[2].material` by counting `[[objects]]` headers up to `line`.
    pub(super) fn index_array_key(&self, keys: &str, line: usize) -> String {
        let (first, rest) = keys.split_once('.').unwrap_or((keys, ""));
        if first != "objects" && first != "materials" {
            return keys.to_string();
        }
        let header = format!("[[{first}]]");
        let count = self
            .text
            .lines()
            .take(line)
            .filter(|l| l.trim() == header)
            .count();
        match (count, rest) {
            (0, _) => keys.to_string(),
            (n, "") => format!("{first}[{}]", n - 1),
            (n, rest) => format!("{first}[{}].{rest}", n - 1),
        }
    }

    pub(super) fn int(&self, v: &Spanned<i64>, field: &str, lo: u32, hi: u32) -> Result<u32> {
        let x = *v.get_ref();
        match u32::try_from(x) {
            Ok(x) if (lo..=hi).contains(&x) => Ok(x),
            _ => Err(self.err(
                v.span(),
                field,
                format!("must be between {lo} and {hi}, got {x}"),
            )),
        }
    }

    /// A point or vector: every component finite and within `MAX_COORDINATE`.
    pub(super) fn vec3(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<DVec3> {
        let p = DVec3::from_array(*v.get_ref());
        check_point(p).map_err(|m| self.err(v.span(), field, m))?;
        Ok(p)
    }

    /// A unit vector from a nonzero one.
    pub(super) fn direction(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<DVec3> {
        check_direction(DVec3::from_array(*v.get_ref())).map_err(|m| self.err(v.span(), field, m))
    }

    pub(super) fn radiance(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<[f32; 3]> {
        to_rgb(*v.get_ref(), true).map_err(|m| self.err(v.span(), field, m))
    }
}
