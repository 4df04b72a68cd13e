//! MagicaVoxel `.vox` files, read with the `dot_vox` crate into one dense label grid.
//!
//! * **Scene graph.** Every model an `nSHP` node shows is placed by the `nTRN` transforms
//!   above it (frame 0: rotation `_r` as a signed permutation, translation `_t`), composed
//!   through the `nGRP` groups, so scenes of many models, larger than 256 a side, come out
//!   whole. A model's centre cell `floor(size / 2)` sits at its frame's translation (the
//!   editor's convention; for a flipped axis of odd size the model lands one cell off the
//!   unflipped one, as voxel centres are rotated about that cell's centre). Nodes marked
//!   `_hidden` and nodes on hidden layers are skipped, with what they hold. Later voxels
//!   overwrite earlier ones in the same cell.
//! * **Animation frames.** One frame is read, frame 0 unless asked ([`VoxFile::volume`]).
//!   The format's notes say of the `PACK` chunk of files without a scene graph (format
//!   150): "if it is absent, only one model in the file; only used for the animation in
//!   0.98.2": the models of such a file are the frames of an animation, and the editor
//!   shows one at a time. Frame `N` is model `N`, its cell `(0, 0, 0)` at the origin. In a
//!   scene graph, `nTRN` frames and the models an `nSHP` lists carry a frame index `_f`
//!   (keyframes); frame `N` takes, of each, the keyframe with the greatest `_f` not past
//!   `N` (the first keyframe before any), and a shape whose models carry no `_f` shows
//!   them all. A file has as many frames as its greatest `_f` plus one.
//! * **Axes.** The file's: z up, right-handed; cell `(i, j, k)` of the result is the
//!   file's voxel `min + (i, j, k)`. The scene keeps these axes (its camera frames any up).
//! * **Colours.** Label `l > 0` is palette entry `l - 1` (`dot_vox`'s 0-based index, the
//!   file's index `l`). Emission comes from `MATL` chunks with `_type = _emit` and the
//!   same id: strength `_emit` times `10^_flux`. The format's documentation names `_flux`
//!   (the editor's "power") without a formula; a decade a step is our reading, and a
//!   scene can override the material. `_ldr` only blends the editor's display and is
//!   ignored.
//!
//! **Hostile files.** Before `dot_vox` sees the bytes, every chunk header is walked: its
//! sizes must fit its parent, `SIZE` must be 1..=256 a side and `XYZI`'s count must fit
//! its chunk. `dot_vox` itself checks counts against the bytes left before allocating;
//! its call is wrapped in `catch_unwind` as a backstop. Voxels outside their model's
//! size, bad rotations and scene graphs that loop or fan out beyond bounds are refused.

use std::collections::HashMap;

use dot_vox::{DotVoxData, SceneNode};

use crate::base::limits::MAX_CELLS;
use crate::{Error, Result};

/// Largest model side the format allows.
pub const MAX_MODEL_SIDE: u32 = 256;
/// Bounds on the scene graph walk: nesting depth and model placements.
const MAX_DEPTH: usize = 64;
const MAX_PLACEMENTS: usize = 1 << 16;
/// A placed scene graph's bounding box may hold at most [`SPARSE_CELLS`] cells, or else at
/// most [`SPARSE_RATIO`] cells per visible voxel (a 16^3 box per voxel): the dense grid is
/// then bounded by the file's voxel data, not by the translations it claims.
pub const SPARSE_CELLS: u64 = 1 << 24;
/// See [`SPARSE_CELLS`].
pub const SPARSE_RATIO: u64 = 4096;

/// A `.vox` file's visible voxels as a dense label grid.
#[derive(Clone, Debug, PartialEq)]
pub struct VoxVolume {
    /// The file's voxel coordinates (z up) of cell `(0, 0, 0)`.
    pub min: [i64; 3],
    /// Cells along x, y and z of the placed models' union.
    pub dims: [u32; 3],
    /// `labels[(z * ny + y) * nx + x]`: 0 empty, else 1 + the 0-based palette index.
    pub labels: Vec<u16>,
    /// Per label (index 0 unused): sRGB colour, 8 bits a channel, and alpha.
    pub colours: Vec<[u8; 4]>,
    /// Per label: emission strength (`_emit x 10^_flux`), 0 for a diffuse material.
    pub emission: Vec<f32>,
}

fn bad(name: &str, msg: impl std::fmt::Display) -> Error {
    Error::input(format!("{name}: {msg}"))
}

/// Walk the chunks of `bytes[at..end]`, checking each one's sizes (see the module docs).
fn prescan(bytes: &[u8], mut at: usize, end: usize, depth: usize, name: &str) -> Result<()> {
    if depth > 2 {
        return Err(bad(name, "chunks nested too deep"));
    }
    while at < end {
        let header = bytes
            .get(at..at + 12)
            .filter(|_| at + 12 <= end)
            .ok_or_else(|| bad(name, format!("truncated chunk header at byte {at}")))?;
        let id = &header[..4];
        let content = u32::from_le_bytes(header[4..8].try_into().expect("4 bytes")) as usize;
        let children = u32::from_le_bytes(header[8..12].try_into().expect("4 bytes")) as usize;
        let body = at + 12;
        let content_end = body
            .checked_add(content)
            .filter(|&e| e <= end)
            .ok_or_else(|| {
                bad(
                    name,
                    format!(
                        "chunk {} at byte {at} claims {content} bytes, only {} left",
                        String::from_utf8_lossy(id),
                        end - body
                    ),
                )
            })?;
        let children_end = content_end
            .checked_add(children)
            .filter(|&e| e <= end)
            .ok_or_else(|| {
                bad(
                    name,
                    format!(
                        "chunk {} at byte {at} claims {children} bytes of children, only {} left",
                        String::from_utf8_lossy(id),
                        end - content_end
                    ),
                )
            })?;
        let c = &bytes[body..content_end];
        let word = |k: usize| {
            c.get(4 * k..4 * k + 4)
                .map(|w| u32::from_le_bytes(w.try_into().expect("4 bytes")))
        };
        match id {
            b"SIZE" => {
                let size = [word(0), word(1), word(2)];
                let Some(size) = size.into_iter().collect::<Option<Vec<u32>>>() else {
                    return Err(bad(name, format!("SIZE chunk at byte {at} is truncated")));
                };
                if size.iter().any(|&s| s == 0 || s > MAX_MODEL_SIDE) {
                    return Err(bad(
                        name,
                        format!(
                            "model size {size:?} at byte {at}: each side must be 1 to {MAX_MODEL_SIDE}"
                        ),
                    ));
                }
            }
            b"XYZI" => {
                let n = word(0)
                    .ok_or_else(|| bad(name, format!("XYZI chunk at byte {at} is truncated")))?;
                if (n as u64) * 4 + 4 > content as u64 {
                    return Err(bad(
                        name,
                        format!("XYZI chunk at byte {at} claims {n} voxels in {content} bytes"),
                    ));
                }
            }
            _ => {}
        }
        if children > 0 {
            prescan(bytes, content_end, children_end, depth + 1, name)?;
        }
        at = children_end;
    }
    Ok(())
}

/// A signed permutation matrix (rows) from an `_r` byte, or `None` if it is not one.
fn rotation(byte: u8) -> Option<[[i64; 3]; 3]> {
    let (a, b) = ((byte & 3) as usize, ((byte >> 2) & 3) as usize);
    if a == 3 || b == 3 || a == b {
        return None;
    }
    let cols = [a, b, 3 - a - b];
    let mut r = [[0i64; 3]; 3];
    for (row, &col) in cols.iter().enumerate() {
        r[row][col] = if byte & (1 << (4 + row)) == 0 { 1 } else { -1 };
    }
    Some(r)
}

fn mul(a: &[[i64; 3]; 3], b: &[[i64; 3]; 3]) -> [[i64; 3]; 3] {
    let mut out = [[0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

fn apply(r: &[[i64; 3]; 3], v: [i64; 3]) -> [i64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| r[i][k] * v[k]).sum())
}

const IDENTITY: [[i64; 3]; 3] = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];

/// One model placed in the file's space: rotation and translation of its centre cell.
struct Placement {
    model: usize,
    r: [[i64; 3]; 3],
    t: [i64; 3],
}

struct Walk<'a> {
    data: &'a DotVoxData,
    name: &'a str,
    /// The animation frame shown.
    frame: u32,
    out: Vec<Placement>,
    visits: usize,
}

/// Of `items` with keyframe indices `index` (`None` counts as 0), the one shown at
/// `frame`: the first with the greatest index not past `frame`, else the first.
fn keyframe<T>(items: &[T], index: impl Fn(&T) -> Option<u32>, frame: u32) -> Option<&T> {
    let mut best: Option<(&T, u32)> = None;
    for item in items {
        let k = index(item).unwrap_or(0);
        if k <= frame && best.is_none_or(|(_, b)| k > b) {
            best = Some((item, k));
        }
    }
    best.map(|(item, _)| item).or(items.first())
}

impl Walk<'_> {
    fn node(&mut self, id: u32, r: [[i64; 3]; 3], t: [i64; 3], depth: usize) -> Result<()> {
        self.visits += 1;
        if depth > MAX_DEPTH || self.visits > MAX_PLACEMENTS {
            return Err(bad(
                self.name,
                "scene graph loops or is too large (more than 64 levels or 65536 nodes visited)",
            ));
        }
        let node = self.data.scenes.get(id as usize).ok_or_else(|| {
            bad(
                self.name,
                format!("scene graph refers to missing node {id}"),
            )
        })?;
        match node {
            SceneNode::Transform {
                attributes,
                frames,
                child,
                layer_id,
            } => {
                let hidden_layer = self
                    .data
                    .layers
                    .get(*layer_id as usize)
                    .is_some_and(|l| l.hidden());
                if attributes.get("_hidden").is_some_and(|h| h == "1") || hidden_layer {
                    return Ok(());
                }
                let frame = keyframe(frames, dot_vox::Frame::frame_index, self.frame)
                    .map(|f| &f.attributes);
                let local_r = match frame.and_then(|f| f.get("_r")) {
                    Some(s) => s
                        .trim()
                        .parse::<u8>()
                        .ok()
                        .and_then(rotation)
                        .ok_or_else(|| {
                            bad(self.name, format!("bad rotation _r {s:?} in node {id}"))
                        })?,
                    None => IDENTITY,
                };
                let local_t = match frame.and_then(|f| f.get("_t")) {
                    Some(s) => {
                        let v: Vec<i64> = s
                            .split_whitespace()
                            .map(str::parse::<i32>)
                            .map(|x| x.map(i64::from))
                            .collect::<std::result::Result<_, _>>()
                            .map_err(|_| {
                                bad(self.name, format!("bad translation _t {s:?} in node {id}"))
                            })?;
                        <[i64; 3]>::try_from(v).map_err(|_| {
                            bad(self.name, format!("bad translation _t {s:?} in node {id}"))
                        })?
                    }
                    None => [0; 3],
                };
                let moved = apply(&r, local_t);
                let t = [0, 1, 2].map(|a| t[a] + moved[a]);
                self.node(*child, mul(&r, &local_r), t, depth + 1)
            }
            SceneNode::Group {
                attributes,
                children,
            } => {
                if attributes.get("_hidden").is_some_and(|h| h == "1") {
                    return Ok(());
                }
                for &c in children {
                    self.node(c, r, t, depth + 1)?;
                }
                Ok(())
            }
            SceneNode::Shape { models, .. } => {
                // An animated shape shows one model a frame; one without keyframes, all.
                let shown: Vec<&dot_vox::ShapeModel> =
                    if models.iter().any(|m| m.frame_index().is_some()) {
                        keyframe(models, dot_vox::ShapeModel::frame_index, self.frame)
                            .into_iter()
                            .collect()
                    } else {
                        models.iter().collect()
                    };
                for m in shown {
                    let model = m.model_id as usize;
                    if model >= self.data.models.len() {
                        return Err(bad(
                            self.name,
                            format!("shape node {id} shows missing model {model}"),
                        ));
                    }
                    if self.out.len() >= MAX_PLACEMENTS {
                        return Err(bad(self.name, "scene graph places more than 65536 models"));
                    }
                    self.out.push(Placement { model, r, t });
                }
                Ok(())
            }
        }
    }
}

/// Reads a `.vox` file from its bytes, its frame 0 ([`VoxFile::volume`]). `name` names
/// it in messages.
pub fn parse(bytes: &[u8], name: &str) -> Result<VoxVolume> {
    VoxFile::read(bytes, name)?.volume(0)
}

/// A `.vox` file read and checked, from which the label grid of any of its animation
/// frames can be made.
pub struct VoxFile {
    data: DotVoxData,
    name: String,
}

impl VoxFile {
    /// Reads a `.vox` file from its bytes (see the module documentation for what is
    /// refused). `name` names it in messages.
    pub fn read(bytes: &[u8], name: &str) -> Result<VoxFile> {
        if bytes.len() < 8 || &bytes[..4] != b"VOX " {
            return Err(bad(name, "not a MagicaVoxel file (no \"VOX \" magic)"));
        }
        prescan(bytes, 8, bytes.len(), 0, name)?;
        let data = std::panic::catch_unwind(|| dot_vox::load_bytes(bytes))
            .map_err(|_| bad(name, "malformed .vox file (the reader gave up)"))?
            .map_err(|e| bad(name, e))?;
        for (k, m) in data.models.iter().enumerate() {
            let s = [m.size.x, m.size.y, m.size.z];
            if let Some(v) = m.voxels.iter().find(|v| {
                u32::from(v.x) >= s[0] || u32::from(v.y) >= s[1] || u32::from(v.z) >= s[2]
            }) {
                return Err(bad(
                    name,
                    format!(
                        "model {k}: voxel ({}, {}, {}) outside its size {s:?}",
                        v.x, v.y, v.z
                    ),
                ));
            }
        }
        Ok(VoxFile {
            data,
            name: name.to_string(),
        })
    }

    /// The number of animation frames: the models of a file without a scene graph, else
    /// one more than the greatest keyframe index `_f` of its scene graph.
    pub fn frames(&self) -> u32 {
        if self.data.scenes.is_empty() {
            return u32::try_from(self.data.models.len())
                .unwrap_or(u32::MAX)
                .max(1);
        }
        let last = self
            .data
            .scenes
            .iter()
            .flat_map(|node| match node {
                SceneNode::Transform { frames, .. } => frames
                    .iter()
                    .filter_map(|f| f.frame_index())
                    .collect::<Vec<_>>(),
                SceneNode::Shape { models, .. } => {
                    models.iter().filter_map(|m| m.frame_index()).collect()
                }
                SceneNode::Group { .. } => Vec::new(),
            })
            .max()
            .unwrap_or(0);
        last.saturating_add(1)
    }

    /// The visible voxels of animation frame `frame` as one dense label grid, with the
    /// palette's colours and emission.
    pub fn volume(&self, frame: u32) -> Result<VoxVolume> {
        let frames = self.frames();
        if frame >= frames {
            return Err(bad(
                &self.name,
                format!(
                    "has {frames} animation frame{} (0 to {}), not frame {frame}",
                    if frames == 1 { "" } else { "s" },
                    frames - 1
                ),
            ));
        }
        let placements = self.placements(frame)?;
        let (min, dims, labels) = self.rasterise(&placements)?;
        let (colours, emission) = self.palette();
        Ok(VoxVolume {
            min,
            dims,
            labels,
            colours,
            emission,
        })
    }

    /// Where frame `frame` places which models.
    fn placements(&self, frame: u32) -> Result<Vec<Placement>> {
        let data = &self.data;
        if data.scenes.is_empty() {
            // No scene graph: model `frame`, its cell (0, 0, 0) at the origin.
            let model = frame as usize;
            let Some(m) = data.models.get(model) else {
                return Ok(Vec::new()); // no models: no visible voxels
            };
            let s = &m.size;
            let t = [s.x, s.y, s.z].map(|d| i64::from(d / 2));
            return Ok(vec![Placement {
                model,
                r: IDENTITY,
                t,
            }]);
        }
        let mut walk = Walk {
            data,
            name: &self.name,
            frame,
            out: Vec::new(),
            visits: 0,
        };
        walk.node(0, IDENTITY, [0; 3], 0)?;
        Ok(walk.out)
    }

    /// The placed models' voxels in one dense label grid: its lowest cell, its size and
    /// its labels (x fastest).
    fn rasterise(&self, placements: &[Placement]) -> Result<([i64; 3], [u32; 3], Vec<u16>)> {
        let (data, name) = (&self.data, self.name.as_str());
        // Cell of voxel v: centre (v + 1/2 - floor(size / 2)) rotated, plus t; in doubled
        // coordinates, to stay in integers.
        let cell = |p: &Placement, v: &dot_vox::Voxel| -> [i64; 3] {
            let s = &data.models[p.model].size;
            let c = [s.x, s.y, s.z].map(|d| i64::from(d / 2));
            let local = [i64::from(v.x), i64::from(v.y), i64::from(v.z)];
            let doubled = apply(&p.r, [0, 1, 2].map(|a| 2 * (local[a] - c[a]) + 1));
            [0, 1, 2].map(|a| (doubled[a] + 2 * p.t[a]).div_euclid(2))
        };
        let mut lo = [i64::MAX; 3];
        let mut hi = [i64::MIN; 3];
        let mut count = 0u64;
        for p in placements {
            for v in &data.models[p.model].voxels {
                let q = cell(p, v);
                for a in 0..3 {
                    lo[a] = lo[a].min(q[a]);
                    hi[a] = hi[a].max(q[a]);
                }
                count += 1;
            }
        }
        if count == 0 {
            return Err(bad(name, "no visible voxels"));
        }
        let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1) as u64);
        let cells = dims.iter().try_fold(1u64, |acc, &d| acc.checked_mul(d));
        if cells.is_none_or(|c| c > MAX_CELLS) || dims.iter().any(|&d| d > u64::from(u16::MAX)) {
            return Err(bad(
                name,
                format!(
                    "the placed models span {dims:?} voxels, beyond {MAX_CELLS} cells or 65535 a side"
                ),
            ));
        }
        // Translations are the file's word: two one-voxel models 1000 voxels apart would
        // claim a 10^9-cell grid from a few hundred bytes. A sparse placement is refused.
        if let Some(c) = cells.filter(|&c| c > SPARSE_CELLS && c / count > SPARSE_RATIO) {
            return Err(bad(
                name,
                format!(
                    "the placed models span {dims:?} voxels ({c} cells) for {count} voxels, more \
                     than {SPARSE_RATIO} cells per voxel: models placed too far apart"
                ),
            ));
        }
        let dims = dims.map(|d| d as u32);
        let mut labels = vec![0u16; cells.unwrap_or(0) as usize];
        for p in placements {
            for v in &data.models[p.model].voxels {
                let q = cell(p, v);
                let [x, y, z] = [0, 1, 2].map(|a| (q[a] - lo[a]) as usize);
                labels[(z * dims[1] as usize + y) * dims[0] as usize + x] = u16::from(v.i) + 1;
            }
        }
        Ok((lo, dims, labels))
    }

    /// Per label, the palette's sRGB colour and alpha, and the emission strength of its
    /// `MATL` (`_emit x 10^_flux` for `_type = _emit`, else 0).
    fn palette(&self) -> (Vec<[u8; 4]>, Vec<f32>) {
        let data = &self.data;
        let mut colours = vec![[0u8; 4]; 257];
        for (k, c) in data.palette.iter().take(256).enumerate() {
            colours[k + 1] = [c.r, c.g, c.b, c.a];
        }
        let by_id: HashMap<u32, &dot_vox::Material> =
            data.materials.iter().map(|m| (m.id, m)).collect();
        let emission = (0..257u32)
            .map(|l| {
                let Some(m) = by_id.get(&l).filter(|m| m.material_type() == Some("_emit")) else {
                    return 0.0;
                };
                // Capped so that the product stays finite in f32 whatever the file says.
                let emit = m
                    .emission()
                    .filter(|e| e.is_finite())
                    .unwrap_or(0.0)
                    .clamp(0.0, 1e6);
                let flux = m
                    .radiant_flux()
                    .filter(|f| f.is_finite())
                    .unwrap_or(0.0)
                    .clamp(0.0, 8.0);
                emit * 10f32.powf(flux)
            })
            .collect();
        (colours, emission)
    }
}
