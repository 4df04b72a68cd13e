//! Buffers and images named by URI: embedded `data:` URIs, or files confined to the glTF
//! file's own folder (after `..` and symlinks).

use std::io::Read;
use std::path::{Component, Path};

use base64::Engine as _;
use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};

use super::{MAX_FILE_BYTES, Reader};
use crate::base::error::Result;

/// Standard base64, padding optional: writers differ on it.
pub(super) const BASE64: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
);

impl Reader<'_> {
    /// The bytes of a URI: `data:` (base64) or a file inside the glTF's folder, at
    /// most `limit` bytes of it.
    pub(super) fn fetch(&self, uri: &str, limit: u64, what: &str) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (meta, payload) = rest
                .split_once(',')
                .ok_or_else(|| self.err(format!("{what}: malformed data URI")))?;
            if !meta.ends_with(";base64") {
                return Err(self.err(format!("{what}: only base64 data URIs are supported")));
            }
            return BASE64
                .decode(payload)
                .map_err(|_| self.err(format!("{what}: bad base64 in data URI")));
        }
        let shown: String = uri.chars().take(200).collect();
        let refuse = |why: &str| self.err(format!("{what}: URI {shown:?} {why}"));
        let Some(folder) = self.folder else {
            return Err(refuse(
                "is external, and this glTF is read without a folder",
            ));
        };
        let decoded = percent_decode(uri).ok_or_else(|| refuse("is not a valid relative URI"))?;
        if decoded.contains(':') || decoded.starts_with(['/', '\\']) {
            return Err(refuse(
                "is absolute (only files in the glTF's own folder are read)",
            ));
        }
        let rel = Path::new(&decoded);
        if rel
            .components()
            .any(|c| matches!(c, Component::RootDir | Component::Prefix(_)))
        {
            return Err(refuse(
                "is absolute (only files in the glTF's own folder are read)",
            ));
        }
        // `..` may not climb above the folder, whatever exists on disk.
        let mut depth = 0usize;
        for c in rel.components() {
            match c {
                Component::Normal(_) => depth += 1,
                Component::ParentDir if depth == 0 => {
                    return Err(refuse("points outside the glTF's own folder"));
                }
                Component::ParentDir => depth -= 1,
                _ => {}
            }
        }
        let base = folder
            .canonicalize()
            .map_err(|e| self.err(format!("{what}: cannot resolve the glTF's folder: {e}")))?;
        let target = base
            .join(rel)
            .canonicalize()
            .map_err(|e| refuse(&format!("cannot be read: {e}")))?;
        if !target.starts_with(&base) {
            return Err(refuse("points outside the glTF's own folder"));
        }
        let file =
            std::fs::File::open(&target).map_err(|e| refuse(&format!("cannot be read: {e}")))?;
        let mut data = Vec::new();
        file.take(limit.min(MAX_FILE_BYTES))
            .read_to_end(&mut data)
            .map_err(|e| refuse(&format!("cannot be read: {e}")))?;
        Ok(data)
    }
}

/// `%xx` escapes decoded; `None` if malformed or not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}
