//! Accessors checked against their views and buffers before the `gltf` crate's reader,
//! whose arithmetic is unchecked, sees them.

use gltf::accessor::Accessor;

use super::Reader;
use crate::base::error::Result;

/// What an accessor is read as.
#[derive(Clone, Copy, Debug)]
pub(super) enum Kind {
    Positions,
    Indices,
    TexCoords,
}

impl Reader<'_> {
    /// Checks that an accessor's declared extent lies inside its view and buffer,
    /// before the crate's reader (whose arithmetic is unchecked) sees it.
    pub(super) fn check_accessor(&self, a: &Accessor, what: &str, kind: Kind) -> Result<()> {
        let bad = |m: &str| self.err(format!("{what}: accessor {}: {m}", a.index()));
        use gltf::accessor::{DataType as D, Dimensions};
        let ok = match kind {
            Kind::Positions => a.data_type() == D::F32 && a.dimensions() == Dimensions::Vec3,
            Kind::Indices => {
                matches!(a.data_type(), D::U8 | D::U16 | D::U32)
                    && a.dimensions() == Dimensions::Scalar
            }
            Kind::TexCoords => {
                matches!(a.data_type(), D::U8 | D::U16 | D::F32)
                    && a.dimensions() == Dimensions::Vec2
            }
        };
        if !ok {
            return Err(bad(&format!(
                "has the wrong type for {kind:?} ({:?} {:?})",
                a.data_type(),
                a.dimensions()
            )));
        }
        if a.sparse().is_some() {
            return Err(bad("sparse accessors are not supported"));
        }
        let view = a.view().ok_or_else(|| bad("has no bufferView"))?;
        let data_len = self.buffers.get(view.buffer().index()).map_or(0, Vec::len) as u64;
        let view_end = (view.offset() as u64).checked_add(view.length() as u64);
        if view_end.is_none_or(|e| e > data_len) {
            return Err(bad("its bufferView lies outside its buffer"));
        }
        if a.count() == 0 {
            return Err(bad("is empty"));
        }
        let size = a.size() as u64;
        let stride = view.stride().map_or(size, |s| s as u64);
        let end = (a.count() as u64 - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(size))
            .and_then(|x| x.checked_add(a.offset() as u64));
        if stride < size || end.is_none_or(|e| e > view.length() as u64) {
            return Err(bad("lies outside its bufferView"));
        }
        Ok(())
    }
}
