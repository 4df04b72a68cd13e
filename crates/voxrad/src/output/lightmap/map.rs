//! A baked lightmap, and the quantity it holds: what the bake gives and the files and
//! the GLB are written from.

use crate::output::lightmap::dilate::Texel;

/// Which quantity a lightmap holds (W/m², linear RGB).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LightmapQuantity {
    /// Radiosity B, the light a surface sends out: what it looks like, its colour and
    /// emission included. The glTF shows it as is.
    #[default]
    Radiosity,
    /// Irradiance H, the light arriving: for engines that multiply it by a surface's
    /// own albedo texture (times `1 / pi`).
    Irradiance,
}

/// One part's lightmap.
#[derive(Clone, Debug, PartialEq)]
pub struct Lightmap {
    /// The part's name, `file#part`.
    pub name: String,
    /// The stem of its files (`CornellBox-Original-floor`), unique among the scene's.
    pub stem: String,
    /// Texels across.
    pub width: u32,
    /// Texels down.
    pub height: u32,
    /// Per texel, row-major from the top: the quantity (W/m², linear RGB); 0 where
    /// [`Lightmap::kinds`] is [`Texel::Empty`].
    pub texels: Vec<[f32; 3]>,
    /// Per texel, what it holds.
    pub kinds: Vec<Texel>,
    /// The part's triangles (indices into the scene's).
    pub triangles: Vec<u32>,
    /// Per triangle, its corners' coordinates in this lightmap (origin at the top left).
    pub uvs: Vec<[[f32; 2]; 3]>,
    /// Whether the coordinates were generated rather than the file's.
    pub generated: bool,
    /// Island texels that found no voxel of their surface: grown over from their
    /// neighbours instead.
    pub unmatched: usize,
}
