//! Baked outputs for other tools: the solved lighting written into formats that voxel
//! editors, 3D viewers and Python read directly.
//!
//! * [`write_vox`]: a MagicaVoxel `.vox` whose palette holds the lit colours (at most 255,
//!   by median cut), split into models of at most 256³ placed by the scene graph.
//! * [`write_gltf`]: the visible faces of the voxel cubes as one glTF mesh (GLB or `.gltf`)
//!   with baked vertex colours.
//! * [`bake_mesh`], [`write_baked_mesh`]: the scene's own triangles, finely subdivided,
//!   with each vertex's radiosity taken from the voxels of its surface around it.
//! * [`write_npy`]: per voxel side arrays (positions, normals, radiosity, irradiance) as
//!   NumPy `.npy` files.
//!
//! Colours follow the PNG path ([`Display`]): the radiance `B / pi`, scaled by
//! `2^exposure`, through the tone curve into `[0, 1]`, and (for 8-bit colours)
//! sRGB-encoded. glTF vertex colours are linear by definition, so they get the
//! tone-mapped linear value instead. Every file goes through
//! [`write_atomic`](crate::base::files::write_atomic).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use glam::{DVec3, Vec3};

use crate::base::files::write_atomic;
use crate::output::display::Display;
use crate::scene::Scene;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;
use crate::{Error, Result};

/// Kinds of file `voxrad solve -o` writes, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VoxelFormat {
    /// PLY point cloud, one vertex per lit side ([`write_ply`](crate::base::files::write_ply)).
    Ply,
    /// MagicaVoxel ([`write_vox`]).
    Vox,
    /// Binary glTF ([`write_gltf`]).
    Glb,
    /// glTF JSON with the buffer embedded as a `data:` URI ([`write_gltf`]).
    Gltf,
}

impl VoxelFormat {
    /// The format named by `path`'s extension (case-insensitive); an input error naming
    /// the accepted ones otherwise.
    pub fn from_path(path: &Path) -> Result<VoxelFormat> {
        match extension(path).as_deref() {
            Some("ply") => Ok(VoxelFormat::Ply),
            Some("vox") => Ok(VoxelFormat::Vox),
            Some("glb") => Ok(VoxelFormat::Glb),
            Some("gltf") => Ok(VoxelFormat::Gltf),
            _ => Err(Error::input(format!(
                "{}: unknown output format: use .ply, .vox, .glb or .gltf",
                path.display()
            ))),
        }
    }
}

/// Kinds of file a baked mesh is written as, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Binary PLY with float radiosity and uchar display colour per vertex.
    Ply,
    Glb,
    Gltf,
}

impl MeshFormat {
    /// The format named by `path`'s extension; an input error otherwise.
    pub fn from_path(path: &Path) -> Result<MeshFormat> {
        match extension(path).as_deref() {
            Some("ply") => Ok(MeshFormat::Ply),
            Some("glb") => Ok(MeshFormat::Glb),
            Some("gltf") => Ok(MeshFormat::Gltf),
            _ => Err(Error::input(format!(
                "{}: unknown baked mesh format: use .ply, .glb or .gltf",
                path.display()
            ))),
        }
    }
}

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
}

/// Whether voxel `i` is part of a surface, and so exported: backing voxels are blockers
/// behind a surface (zero area) and are left out, as in the PLY.
pub fn exported(scene: &VoxelScene, i: usize) -> bool {
    scene.proxy(i).is_none() || scene.edge_surfaces(i).is_some()
}

/// That `solution` has a value for every side of `scene` (a mismatch is a bug, not input).
pub(crate) fn check_solution(path: &Path, scene: &VoxelScene, solution: &Solution) -> Result<()> {
    let sides = 2 * scene.voxels.len();
    if solution.radiosity.len() < sides || solution.irradiance.len() < sides {
        return Err(Error::Other(format!(
            "{}: solution has {} radiosity and {} irradiance values for {} voxels",
            path.display(),
            solution.radiosity.len(),
            solution.irradiance.len(),
            scene.voxels.len()
        )));
    }
    Ok(())
}

/// The 8-bit sRGB display colour of radiosity `b`, as in the PNG and the PLY.
pub fn display_colour(b: [f32; 3], display: &Display) -> [u8; 3] {
    display.srgb8(b.map(|c| c * std::f32::consts::FRAC_1_PI))
}

/// The linear display colour of radiosity `b` in `[0, 1]`, tone-mapped as the PNG is: the
/// value a glTF viewer sRGB-encodes itself.
pub fn linear_colour(b: [f32; 3], display: &Display) -> [f32; 3] {
    display.linear(b.map(|c| c * std::f32::consts::FRAC_1_PI))
}

const AXES: [Vec3; 6] = [
    Vec3::X,
    Vec3::NEG_X,
    Vec3::Y,
    Vec3::NEG_Y,
    Vec3::Z,
    Vec3::NEG_Z,
];

/// The radiosity a single-coloured voxel shows: the mean of the distinct sides it shows
/// from the six axis directions (both sides of a two-sided plate, each surface of an edge).
pub fn voxel_radiosity(scene: &VoxelScene, solution: &Solution, i: usize) -> [f32; 3] {
    let v = &scene.voxels[i];
    let mut shown: Vec<(usize, usize)> = AXES
        .iter()
        .copied()
        .chain([v.side_normal(0), v.side_normal(1)])
        .filter_map(|d| scene.shown_side(i, d))
        .collect();
    shown.sort_unstable();
    shown.dedup();
    if shown.is_empty() {
        shown.push((i, 0));
    }
    let mut sum = [0.0f32; 3];
    for (j, s) in &shown {
        let b = solution.radiosity[2 * j + s];
        for c in 0..3 {
            sum[c] += b[c];
        }
    }
    sum.map(|c| c / shown.len() as f32)
}

// ---------------------------------------------------------------------------------------
// Palette quantisation
// ---------------------------------------------------------------------------------------

/// Channel weights for measuring a box's extent in sRGB-encoded space: the encoding is
/// roughly perceptually uniform in lightness, and the eye tells greens apart best.
const CHANNEL_WEIGHT: [f32; 3] = [1.0, 1.2, 0.8];

/// Reduce `colours` to a palette of at most `max` entries by median cut (deterministic:
/// the result depends only on the multiset of colours). Returns the palette and, for
/// each colour, its palette index. Fewer distinct colours than `max` are kept exactly.
pub fn quantize(colours: &[[u8; 3]], max: usize) -> (Vec<[u8; 3]>, Vec<usize>) {
    let max = max.max(1);
    let mut histogram: BTreeMap<[u8; 3], u32> = BTreeMap::new();
    for c in colours {
        *histogram.entry(*c).or_default() += 1;
    }
    let mut unique: Vec<([u8; 3], u32)> = histogram.into_iter().collect();
    if unique.len() <= max {
        let palette: Vec<[u8; 3]> = unique.iter().map(|(c, _)| *c).collect();
        let index = colours
            .iter()
            .map(|c| palette.binary_search(c).expect("colour in palette"))
            .collect();
        return (palette, index);
    }

    // Boxes are ranges of `unique`, kept contiguous by sorting each box before splitting.
    let extent = |cells: &[([u8; 3], u32)]| -> (f32, usize) {
        (0..3)
            .map(|ch| {
                let lo = cells.iter().map(|(c, _)| c[ch]).min().unwrap_or(0);
                let hi = cells.iter().map(|(c, _)| c[ch]).max().unwrap_or(0);
                (f32::from(hi - lo) * CHANNEL_WEIGHT[ch], ch)
            })
            .fold((-1.0, 0), |best, e| if e.0 > best.0 { e } else { best })
    };
    let mut boxes: Vec<std::ops::Range<usize>> = std::iter::once(0..unique.len()).collect();
    while boxes.len() < max {
        // The widest box that still holds two colours; ties to the first.
        let Some((b, (_, channel))) = boxes
            .iter()
            .enumerate()
            .filter(|(_, r)| r.len() > 1)
            .map(|(b, r)| (b, extent(&unique[r.clone()])))
            .fold(None, |best: Option<(usize, (f32, usize))>, e| match best {
                Some(bb) if bb.1.0 >= e.1.0 => Some(bb),
                _ => Some(e),
            })
        else {
            break;
        };
        let range = boxes[b].clone();
        let cells = &mut unique[range.clone()];
        cells.sort_unstable_by_key(|(c, _)| (c[channel], *c));
        // Split at the count-weighted median, leaving at least one colour on each side.
        let total: u64 = cells.iter().map(|(_, n)| u64::from(*n)).sum();
        let mut acc = 0u64;
        let mut at = 1;
        for (k, (_, n)) in cells.iter().enumerate() {
            acc += u64::from(*n);
            if 2 * acc >= total {
                at = k + 1;
                break;
            }
        }
        let at = at.clamp(1, cells.len() - 1);
        boxes[b] = range.start..range.start + at;
        boxes.push(range.start + at..range.end);
    }

    let mut palette = Vec::with_capacity(boxes.len());
    let mut entry_of: HashMap<[u8; 3], usize> = HashMap::new();
    for (k, r) in boxes.iter().enumerate() {
        let cells = &unique[r.clone()];
        let total: f64 = cells.iter().map(|(_, n)| f64::from(*n)).sum();
        let mean = [0, 1, 2].map(|ch| {
            let s: f64 = cells
                .iter()
                .map(|(c, n)| f64::from(c[ch]) * f64::from(*n))
                .sum();
            (s / total).round() as u8
        });
        palette.push(mean);
        for (c, _) in cells {
            entry_of.insert(*c, k);
        }
    }
    let index = colours.iter().map(|c| entry_of[c]).collect();
    (palette, index)
}

// ---------------------------------------------------------------------------------------
// MagicaVoxel
// ---------------------------------------------------------------------------------------

/// Largest edge of one MagicaVoxel model.
pub const VOX_MODEL_SIZE: u32 = 256;

/// Where voxel `p` of a grid of `dims` lands in the `.vox` world, before the models'
/// centring: MagicaVoxel is z-up, voxrad's scenes are y-up (as glTF), so the scene is
/// turned a quarter about x: `(x, y, z) -> (x, -z, y)`, shifted to stay non-negative.
pub fn vox_position(dims: [u32; 3], p: [u32; 3]) -> [u32; 3] {
    [p[0], dims[2] - 1 - p[2], p[1]]
}

/// The `.vox` of the exported voxels, each coloured by [`voxel_radiosity`] through
/// [`display_colour`] and a palette of at most 255 entries ([`quantize`]).
///
/// The world is cut into models of at most [`VOX_MODEL_SIZE`]³, each placed by an nTRN
/// node under one nGRP, so scenes wider than 256 voxels keep their shape. A model of
/// size `s` translated by `t` holds world voxel `t + v - floor(s / 2)` at `v`, the way
/// MagicaVoxel centres models; the whole scene is centred on the origin in x and y and
/// stands on z = 0.
pub fn vox_data(scene: &VoxelScene, solution: &Solution, display: &Display) -> dot_vox::DotVoxData {
    use dot_vox::{Color, Dict, Frame, Layer, Model, SceneNode, ShapeModel, Size, Voxel};

    let dims = scene.grid.dims;
    let world_dims = [dims[0], dims[2], dims[1]];
    let kept: Vec<usize> = (0..scene.voxels.len())
        .filter(|&i| exported(scene, i))
        .collect();
    let colours: Vec<[u8; 3]> = kept
        .iter()
        .map(|&i| display_colour(voxel_radiosity(scene, solution, i), display))
        .collect();
    let (palette, index) = quantize(&colours, 255);

    // Voxels by model, models in order of their chunk coordinates (deterministic).
    let mut chunks: BTreeMap<[u32; 3], Vec<Voxel>> = BTreeMap::new();
    for (k, &i) in kept.iter().enumerate() {
        let p = vox_position(dims, scene.voxels[i].pos);
        let chunk = p.map(|c| c / VOX_MODEL_SIZE);
        let local = p.map(|c| (c % VOX_MODEL_SIZE) as u8);
        chunks.entry(chunk).or_default().push(Voxel {
            x: local[0],
            y: local[1],
            z: local[2],
            i: index[k] as u8,
        });
    }

    let centre = [world_dims[0] / 2, world_dims[1] / 2, 0];
    let mut models = Vec::new();
    // 0: root transform, 1: the group, then a transform and a shape per model.
    let mut nodes = vec![
        SceneNode::Transform {
            attributes: Dict::default(),
            frames: vec![Frame {
                attributes: Dict::default(),
            }],
            child: 1,
            layer_id: u32::MAX,
        },
        SceneNode::Group {
            attributes: Dict::default(),
            children: Vec::new(),
        },
    ];
    for (chunk, voxels) in chunks {
        let size = [0, 1, 2].map(|a| {
            let start = chunk[a] * VOX_MODEL_SIZE;
            (world_dims[a] - start).min(VOX_MODEL_SIZE)
        });
        let t = [0, 1, 2].map(|a| {
            i64::from(chunk[a] * VOX_MODEL_SIZE) + i64::from(size[a] / 2) - i64::from(centre[a])
        });
        let model_id = models.len() as u32;
        models.push(Model {
            size: Size {
                x: size[0],
                y: size[1],
                z: size[2],
            },
            voxels,
        });
        let transform = nodes.len() as u32;
        let mut frame = Dict::default();
        frame.insert("_t".into(), format!("{} {} {}", t[0], t[1], t[2]));
        nodes.push(SceneNode::Transform {
            attributes: Dict::default(),
            frames: vec![Frame { attributes: frame }],
            child: transform + 1,
            layer_id: 0,
        });
        nodes.push(SceneNode::Shape {
            attributes: Dict::default(),
            models: vec![ShapeModel {
                model_id,
                attributes: Dict::default(),
            }],
        });
        if let SceneNode::Group { children, .. } = &mut nodes[1] {
            children.push(transform);
        }
    }

    // The file's palette has 256 entries; voxel colour index `i` uses entry `i`.
    let mut colours: Vec<Color> = palette
        .iter()
        .map(|c| Color {
            r: c[0],
            g: c[1],
            b: c[2],
            a: 255,
        })
        .collect();
    colours.resize(
        256,
        Color {
            r: 0,
            g: 0,
            b: 0,
            a: 255,
        },
    );
    let mut layer = Dict::default();
    layer.insert("_name".into(), "voxrad".into());
    dot_vox::DotVoxData {
        version: 150,
        index_map: Vec::new(),
        models,
        palette: colours,
        materials: Vec::new(),
        scenes: nodes,
        layers: vec![Layer { attributes: layer }],
    }
}

/// Write the exported voxels as a MagicaVoxel `.vox` ([`vox_data`]).
pub fn write_vox(
    path: &Path,
    scene: &VoxelScene,
    solution: &Solution,
    display: &Display,
) -> Result<()> {
    check_solution(path, scene, solution)?;
    let data = vox_data(scene, solution, display);
    let mut bytes = Vec::new();
    data.write_vox(&mut bytes)
        .map_err(|e| Error::Other(format!("{}: VOX encoding failed: {e}", path.display())))?;
    write_atomic(path, |w| w.write_all(&bytes))
}

// ---------------------------------------------------------------------------------------
// Meshes and glTF
// ---------------------------------------------------------------------------------------

/// A triangle mesh with radiosity per vertex, world coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    /// Radiosity (W/m², linear RGB) of each vertex.
    pub radiosity: Vec<[f32; 3]>,
    /// Three per triangle, counter-clockwise seen from the normal's side.
    pub indices: Vec<u32>,
    /// Vertices for which no voxel of their surface was found (left at zero).
    pub unmatched: usize,
}

/// The visible faces of the exported voxels' cubes: a face is kept where the 6-neighbour
/// across it is not an exported voxel. Each face is a quad of its own (4 vertices, so it
/// keeps its own colour): the radiosity of the side the voxel shows towards the face's
/// normal, and zero where it shows none (the unlit back of a one-sided surface).
pub fn voxel_surface(scene: &VoxelScene, solution: &Solution) -> Mesh {
    let grid = &scene.grid;
    let mut mesh = Mesh::default();
    for i in (0..scene.voxels.len()).filter(|&i| exported(scene, i)) {
        let p = scene.voxels[i].pos;
        for axis in 0..3 {
            for positive in [false, true] {
                let mut q = p.map(i64::from);
                q[axis] += if positive { 1 } else { -1 };
                if scene.find(q).is_some_and(|j| exported(scene, j)) {
                    continue;
                }
                let mut normal = Vec3::ZERO;
                normal[axis] = if positive { 1.0 } else { -1.0 };
                let b = scene
                    .shown_side(i, normal)
                    .map_or([0.0; 3], |(j, s)| solution.radiosity[2 * j + s]);
                // (axis, u, v) cyclic, so e_u x e_v = +e_axis: counter-clockwise from +axis.
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let corner = |cu: u32, cv: u32| {
                    let mut c = p;
                    c[axis] += u32::from(positive);
                    c[u] += cu;
                    c[v] += cv;
                    let w = grid.origin
                        + DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) * grid.voxel_size;
                    w.as_vec3().to_array()
                };
                let quad = if positive {
                    [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                } else {
                    [corner(0, 0), corner(0, 1), corner(1, 1), corner(1, 0)]
                };
                let base = mesh.positions.len() as u32;
                mesh.positions.extend(quad);
                mesh.normals.extend([normal.to_array(); 4]);
                mesh.radiosity.extend([b; 4]);
                mesh.indices
                    .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
    }
    mesh
}

/// Whether glTF output is binary (GLB) or JSON with an embedded buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GltfKind {
    Glb,
    Json,
}

/// Write the voxel surface ([`voxel_surface`]) as glTF.
pub fn write_gltf(
    path: &Path,
    scene: &VoxelScene,
    solution: &Solution,
    kind: GltfKind,
    display: &Display,
) -> Result<()> {
    check_solution(path, scene, solution)?;
    let mesh = voxel_surface(scene, solution);
    write_mesh_gltf(path, &mesh, kind, display, false)
}

/// Write `mesh` as glTF 2.0: one mesh, one primitive, with POSITION, NORMAL, COLOR_0
/// (linear float RGB, [`linear_colour`]) and `_RADIOSITY` (float RGB, W/m²), u32
/// indices and an unlit material (the lighting is baked). `double_sided` for surfaces
/// seen from both sides.
pub fn write_mesh_gltf(
    path: &Path,
    mesh: &Mesh,
    kind: GltfKind,
    display: &Display,
    double_sided: bool,
) -> Result<()> {
    let colours: Vec<[f32; 3]> = mesh
        .radiosity
        .iter()
        .map(|b| linear_colour(*b, display))
        .collect();
    let (root, bin) = gltf_root(mesh, &colours, double_sided, kind)
        .map_err(|e| Error::Other(format!("{}: glTF encoding failed: {e}", path.display())))?;
    let json = root
        .to_vec()
        .map_err(|e| Error::Other(format!("{}: glTF encoding failed: {e}", path.display())))?;
    match kind {
        GltfKind::Json => write_atomic(path, |w| {
            w.write_all(&json)?;
            w.write_all(b"\n")
        }),
        GltfKind::Glb => {
            let json_pad = json.len().next_multiple_of(4) - json.len();
            let bin_pad = bin.len().next_multiple_of(4) - bin.len();
            let total = 12 + 8 + json.len() + json_pad + 8 + bin.len() + bin_pad;
            let total = u32::try_from(total).map_err(|_| {
                Error::Other(format!(
                    "{}: mesh too large for GLB (over 4 GiB)",
                    path.display()
                ))
            })?;
            write_atomic(path, |w| {
                w.write_all(b"glTF")?;
                w.write_all(&2u32.to_le_bytes())?;
                w.write_all(&total.to_le_bytes())?;
                w.write_all(&((json.len() + json_pad) as u32).to_le_bytes())?;
                w.write_all(b"JSON")?;
                w.write_all(&json)?;
                w.write_all(&b"    "[..json_pad])?;
                w.write_all(&((bin.len() + bin_pad) as u32).to_le_bytes())?;
                w.write_all(b"BIN\0")?;
                w.write_all(&bin)?;
                w.write_all(&[0u8; 3][..bin_pad])
            })
        }
    }
}

/// The glTF document and its binary buffer (embedded as a `data:` URI for `Json`).
fn gltf_root(
    mesh: &Mesh,
    colours: &[[f32; 3]],
    double_sided: bool,
    kind: GltfKind,
) -> std::result::Result<(gltf_json::Root, Vec<u8>), String> {
    use gltf_json::accessor::{ComponentType, GenericComponentType, Type};
    use gltf_json::buffer::Target;
    use gltf_json::validation::{Checked::Valid, USize64};
    use gltf_json::{Accessor, Index, Root, buffer, material, mesh as gmesh, scene};

    let n = mesh.positions.len();
    if mesh.normals.len() != n || mesh.radiosity.len() != n || colours.len() != n {
        return Err("vertex arrays differ in length".into());
    }
    let mut bin: Vec<u8> = Vec::new();
    let mut root = Root::default();
    root.asset.generator = Some(format!("voxrad {}", env!("CARGO_PKG_VERSION")));
    let buffer_index: Index<buffer::Buffer> = Index::new(0);

    let push_view = |root: &mut Root, bin: &mut Vec<u8>, bytes: Vec<u8>, target: Target| {
        let offset = bin.len();
        bin.extend_from_slice(&bytes);
        root.push(buffer::View {
            buffer: buffer_index,
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: Some(Valid(target)),
            extensions: None,
            extras: Default::default(),
        })
    };
    let floats = |v: &[[f32; 3]]| -> Vec<u8> {
        v.iter()
            .flat_map(|a| a.iter().flat_map(|f| f.to_le_bytes()))
            .collect()
    };
    let vec3_accessor =
        |view, count: usize, name: &str, bounds: Option<([f32; 3], [f32; 3])>| Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(GenericComponentType(ComponentType::F32)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(Type::Vec3),
            min: bounds.map(|b| serde_json::json!(b.0)),
            max: bounds.map(|b| serde_json::json!(b.1)),
            name: Some(name.into()),
            normalized: false,
            sparse: None,
        };

    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in &mesh.positions {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let bounds = (n > 0).then_some((lo, hi));

    let mut attributes = BTreeMap::new();
    for (semantic, data, name, b) in [
        (
            gmesh::Semantic::Positions,
            &mesh.positions,
            "positions",
            bounds,
        ),
        (gmesh::Semantic::Normals, &mesh.normals, "normals", None),
        (
            gmesh::Semantic::Colors(0),
            &colours.to_vec(),
            "colours",
            None,
        ),
        (
            gmesh::Semantic::Extras("RADIOSITY".into()),
            &mesh.radiosity,
            "radiosity",
            None,
        ),
    ] {
        let view = push_view(&mut root, &mut bin, floats(data), Target::ArrayBuffer);
        let accessor = root.push(vec3_accessor(view, n, name, b));
        attributes.insert(Valid(semantic), accessor);
    }
    let index_bytes: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let view = push_view(&mut root, &mut bin, index_bytes, Target::ElementArrayBuffer);
    let indices = root.push(Accessor {
        buffer_view: Some(view),
        byte_offset: None,
        count: USize64::from(mesh.indices.len()),
        component_type: Valid(GenericComponentType(ComponentType::U32)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(Type::Scalar),
        min: None,
        max: None,
        name: Some("indices".into()),
        normalized: false,
        sparse: None,
    });

    let material = root.push(material::Material {
        double_sided,
        name: Some("baked".into()),
        // The update is needed where another crate turns on more material extensions.
        #[allow(clippy::needless_update)]
        extensions: Some(gltf_json::extensions::material::Material {
            unlit: Some(gltf_json::extensions::material::Unlit {}),
            ..Default::default()
        }),
        ..Default::default()
    });
    root.extensions_used.push("KHR_materials_unlit".into());

    let mesh_index = root.push(gmesh::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some("voxrad".into()),
        primitives: vec![gmesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(material),
            mode: Valid(gmesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    });
    let node = root.push(scene::Node {
        mesh: Some(mesh_index),
        name: Some("voxrad".into()),
        ..Default::default()
    });
    let scene_index = root.push(scene::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("voxrad".into()),
        nodes: vec![node],
    });
    root.scene = Some(scene_index);

    let uri = match kind {
        GltfKind::Glb => None,
        GltfKind::Json => Some(format!(
            "data:application/octet-stream;base64,{}",
            base64(&bin)
        )),
    };
    root.push(buffer::Buffer {
        byte_length: USize64::from(bin.len()),
        name: None,
        uri,
        extensions: None,
        extras: Default::default(),
    });
    Ok((root, bin))
}

/// Standard base64 with padding. Written here because it is a dozen lines and the only
/// use is the embedded `.gltf` buffer: not worth a dependency.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = u32::from(b[0]) << 16 | u32::from(b[1]) << 8 | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// Baked input mesh
// ---------------------------------------------------------------------------------------

/// Radius, in voxels, around a vertex within which voxels of its surface are averaged.
const BAKE_RADIUS: f64 = 1.5;

/// How far (voxels) a voxel centre may be from a triangle's plane and still be taken for
/// its surface: a conservative voxel's centre is within `sqrt(3) / 2` of it.
const BAKE_PLANE_DISTANCE: f64 = 0.9;

/// Lowest cosine between a voxel side's normal and a triangle's for the side to count.
const BAKE_MIN_COS: f32 = 0.5;

/// Triangles meeting at a vertex share it (and a smoothed normal) when their normals are
/// within about 37° (cosine 0.8): curved meshes blend, creases and box corners stay sharp.
const CREASE_COS: f64 = 0.8;

/// The scene's triangles with per-vertex radiosity from the voxel solution.
///
/// A vertex gets the distance-weighted mean radiosity of the exported voxel sides within
/// 1.5 voxels whose normal agrees with the vertex normal (cosine above 0.5) and whose
/// centre lies on the tangent plane (within 0.9 voxels); failing that, the nearest side
/// within 8 voxels that faces the same way (cosine above 0). Triangles are subdivided so
/// no edge is longer than about `spacing` voxels (a big quad with only its corners
/// coloured would show no lighting). Where triangles meet, those whose normals agree
/// within a crease angle share one vertex with their area-weighted mean normal, so
/// colours blend across a surface. A two-sided triangle is written once, with the
/// radiosity of its front.
pub fn bake_mesh(scene: &Scene, voxels: &VoxelScene, solution: &Solution, spacing: f64) -> Mesh {
    let step = spacing.max(0.1) * voxels.grid.voxel_size;
    // Pass 1: every triangle's lattice points, welded by position into groups.
    let mut group_of: HashMap<[u64; 3], u32> = HashMap::new();
    let mut points: Vec<DVec3> = Vec::new();
    let mut incident: Vec<Vec<u32>> = Vec::new();
    let mut crosses: Vec<DVec3> = Vec::new();
    // Sub-triangles: their corner groups and the scene triangle they come from.
    let mut subs: Vec<([u32; 3], u32)> = Vec::new();
    let mut lattice: Vec<u32> = Vec::new();
    for t in &scene.triangles {
        let cross = t.cross();
        let len = cross.length();
        if !(len > 0.0 && len.is_finite()) {
            continue;
        }
        let tri = crosses.len() as u32;
        crosses.push(cross);
        let [a, b, c] = t.vertices;
        let longest = (b - a).length().max((c - a).length()).max((c - b).length());
        // Capped: a sliver far longer than the grid is finely cut along all edges anyway.
        let n = ((longest / step).ceil() as usize).clamp(1, 2048);
        // Vertex (i, j) = a + i/n (b - a) + j/n (c - a), for i + j <= n, row by row; the
        // same formula on a shared edge gives the same point, so neighbours weld.
        lattice.clear();
        for i in 0..=n {
            for j in 0..=n - i {
                let p = a + (b - a) * (i as f64 / n as f64) + (c - a) * (j as f64 / n as f64);
                let key = p.to_array().map(|f| (f + 0.0).to_bits());
                let g = *group_of.entry(key).or_insert_with(|| {
                    points.push(p);
                    incident.push(Vec::new());
                    (points.len() - 1) as u32
                });
                if incident[g as usize].last() != Some(&tri) {
                    incident[g as usize].push(tri);
                }
                lattice.push(g);
            }
        }
        // Row i starts at sum_{k<i} (n + 1 - k).
        let at = |i: usize, j: usize| lattice[i * (n + 1) - i * i.saturating_sub(1) / 2 + j];
        for i in 0..n {
            for j in 0..n - i {
                subs.push(([at(i, j), at(i + 1, j), at(i, j + 1)], tri));
                if i + j + 1 < n {
                    subs.push(([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)], tri));
                }
            }
        }
    }
    drop(group_of);

    // Pass 2: at each point, cluster the triangles by normal; one vertex per cluster.
    let mut mesh = Mesh::default();
    let mut vertex_of: Vec<Vec<u32>> = Vec::with_capacity(points.len());
    for (g, tris) in incident.iter().enumerate() {
        // (first unit normal, area-weighted normal sum) of each cluster.
        let mut clusters: Vec<(DVec3, DVec3)> = Vec::new();
        let mut member = Vec::with_capacity(tris.len());
        for &t in tris {
            let cross = crosses[t as usize];
            let unit = cross.normalize();
            let k = match clusters.iter().position(|c| c.0.dot(unit) > CREASE_COS) {
                Some(k) => k,
                None => {
                    clusters.push((unit, DVec3::ZERO));
                    clusters.len() - 1
                }
            };
            clusters[k].1 += cross;
            member.push(k);
        }
        let base = mesh.positions.len() as u32;
        for (first, sum) in &clusters {
            let normal = sum.try_normalize().unwrap_or(*first).as_vec3();
            let value = sample(voxels, solution, points[g], normal);
            mesh.unmatched += usize::from(value.is_none());
            mesh.positions.push(points[g].as_vec3().to_array());
            mesh.normals.push(normal.to_array());
            mesh.radiosity.push(value.unwrap_or([0.0; 3]));
        }
        vertex_of.push(member.iter().map(|&k| base + k as u32).collect());
    }

    // Pass 3: the sub-triangles, each corner the vertex of its triangle's cluster there.
    mesh.indices.reserve(3 * subs.len());
    for (corners, tri) in subs {
        for g in corners {
            let g = g as usize;
            let k = incident[g]
                .iter()
                .position(|&t| t == tri)
                .expect("triangle listed at its corner");
            mesh.indices.push(vertex_of[g][k]);
        }
    }
    mesh
}

/// The radiosity of the surface through world point `p` facing `normal`, from the
/// voxels around it, with the baking kernel (see [`bake_mesh`]).
fn sample(scene: &VoxelScene, solution: &Solution, p: DVec3, normal: Vec3) -> Option<[f32; 3]> {
    surface_radiosity(
        scene,
        solution,
        p,
        normal,
        None,
        BAKE_RADIUS,
        BAKE_RADIUS + 0.5,
    )
}

/// The radiosity of the surface through world point `p` facing `normal`, interpolated
/// from the exported voxel sides of that surface: those within `radius` voxels whose
/// normal agrees with `normal` (cosine above 0.5) and whose centre lies on the tangent
/// plane (within 0.9 voxels), weighted by the tent `1 - d / support` of their distance
/// `d`; failing that, the nearest side within 8 voxels that faces the same way (cosine
/// above 0). `None` when there is none. Shared by the baked mesh and the smooth render
/// ([`crate::output::smooth`]), which takes `support == radius` so weights fade to zero at the
/// edge and colours vary continuously along a surface. With `material`, only sides of
/// that material count (then, failing them, any): a lamp set into a ceiling, in the same
/// plane, must not bleed into it.
pub(crate) fn surface_radiosity(
    scene: &VoxelScene,
    solution: &Solution,
    p: DVec3,
    normal: Vec3,
    material: Option<u32>,
    radius: f64,
    support: f64,
) -> Option<[f32; 3]> {
    let g = scene.grid.to_grid(p);
    let n = normal.as_dvec3();
    // Calls `found(distance, radiosity)` for each matching side within `radius` voxels.
    // No list is collected: the render calls this for every sample of every pixel.
    let around =
        |radius: f64, min_cos: f32, material: Option<u32>, found: &mut dyn FnMut(f64, [f32; 3])| {
            let lo = (g - radius).floor();
            let hi = (g + radius).floor();
            for x in lo.x as i64..=hi.x as i64 {
                for y in lo.y as i64..=hi.y as i64 {
                    for z in lo.z as i64..=hi.z as i64 {
                        let centre = DVec3::new(x as f64, y as f64, z as f64) + 0.5;
                        let d = centre.distance(g);
                        if d > radius || (centre - g).dot(n).abs() > BAKE_PLANE_DISTANCE {
                            continue;
                        }
                        let Some(i) = scene.find([x, y, z]).filter(|&i| exported(scene, i)) else {
                            continue;
                        };
                        let Some(k) = facing_side(scene, i, normal, min_cos) else {
                            continue;
                        };
                        if material.is_none_or(|m| scene.voxels[k / 2].material[k % 2] == m) {
                            found(d, solution.radiosity[k]);
                        }
                    }
                }
            }
        };
    // The material's own sides first; any side when it has none near (a sliver of a
    // triangle whose voxels another surface owns).
    let filters = if material.is_some() {
        vec![material, None]
    } else {
        vec![None]
    };
    for &only in &filters {
        let mut sum = [0.0f64; 3];
        let mut total = 0.0;
        around(radius, BAKE_MIN_COS, only, &mut |d, b| {
            // A tent: the nearest voxels count most.
            let w = (1.0 - d / support).max(0.0);
            for c in 0..3 {
                sum[c] += w * f64::from(b[c]);
            }
            total += w;
        });
        if total > 0.0 {
            return Some(sum.map(|s| (s / total) as f32));
        }
    }
    for &only in &filters {
        let mut nearest: Option<(f64, [f32; 3])> = None;
        around(8.0, 0.0, only, &mut |d, b| {
            if nearest.is_none_or(|(best, _)| d < best) {
                nearest = Some((d, b));
            }
        });
        if let Some((_, b)) = nearest {
            return Some(b);
        }
    }
    None
}

/// The solution index (`2 * voxel + side`) of the side of voxel `i` that faces along
/// `normal` with a cosine above `min_cos`, if any: an edge voxel's best surface (through
/// its proxy), else the voxel's own side facing that way.
fn facing_side(scene: &VoxelScene, i: usize, normal: Vec3, min_cos: f32) -> Option<usize> {
    if let Some(surfaces) = scene.edge_surfaces(i) {
        let best = surfaces
            .iter()
            .filter(|s| s.proxy != u32::MAX && s.normal.dot(normal) > min_cos)
            .max_by(|a, b| a.normal.dot(normal).total_cmp(&b.normal.dot(normal)));
        // On a curved, finely cut mesh most surfaces through an edge voxel have no voxel
        // of their own: the voxel's own sides stand for them.
        if let Some(s) = best {
            return Some(2 * s.proxy as usize);
        }
    }
    let v = &scene.voxels[i];
    let sides = if v.two_sided() { 2 } else { 1 };
    (0..sides)
        .find(|&s| v.side_normal(s).dot(normal) > min_cos)
        .map(|s| 2 * scene.proxy(i).unwrap_or(i) + s)
}

/// Write a baked mesh ([`bake_mesh`]) as PLY or glTF, chosen by `path`'s extension.
///
/// The PLY is binary little-endian: per vertex `x y z nx ny nz radiosity_{r,g,b}`
/// (float) and `red green blue` (uchar, [`display_colour`]), then faces as
/// `list uchar uint vertex_indices`.
pub fn write_baked_mesh(path: &Path, mesh: &Mesh, display: &Display) -> Result<()> {
    match MeshFormat::from_path(path)? {
        MeshFormat::Glb => write_mesh_gltf(path, mesh, GltfKind::Glb, display, true),
        MeshFormat::Gltf => write_mesh_gltf(path, mesh, GltfKind::Json, display, true),
        MeshFormat::Ply => write_atomic(path, |w| {
            write!(
                w,
                "ply\nformat binary_little_endian 1.0\n\
                 comment voxrad: scene triangles with radiosity baked per vertex\n\
                 element vertex {}\n",
                mesh.positions.len()
            )?;
            for name in ["x", "y", "z", "nx", "ny", "nz"] {
                writeln!(w, "property float {name}")?;
            }
            for c in ["r", "g", "b"] {
                writeln!(w, "property float radiosity_{c}")?;
            }
            for name in ["red", "green", "blue"] {
                writeln!(w, "property uchar {name}")?;
            }
            writeln!(
                w,
                "element face {}\nproperty list uchar uint vertex_indices\nend_header",
                mesh.indices.len() / 3
            )?;
            for k in 0..mesh.positions.len() {
                let b = mesh.radiosity[k];
                for f in mesh.positions[k].iter().chain(&mesh.normals[k]).chain(&b) {
                    w.write_all(&f.to_le_bytes())?;
                }
                w.write_all(&display_colour(b, display))?;
            }
            for tri in mesh.indices.chunks_exact(3) {
                w.write_all(&[3])?;
                for i in tri {
                    w.write_all(&i.to_le_bytes())?;
                }
            }
            Ok(())
        }),
    }
}

// ---------------------------------------------------------------------------------------
// NumPy
// ---------------------------------------------------------------------------------------

/// The files [`write_npy`] writes, in order.
pub const NPY_FILES: [&str; 5] = [
    "positions.npy",
    "normals.npy",
    "radiosity.npy",
    "irradiance.npy",
    "voxel_side.npy",
];

/// Write per voxel side arrays into directory `dir` (created if missing), one row per
/// lit side in the PLY's order: `positions` (N×3 `<f4`, voxel centres, scene units),
/// `normals` (N×3 `<f4`), `radiosity` and `irradiance` (N×3 `<f4`, W/m², linear RGB) and
/// `voxel_side` (N×2 `<u4`: voxel index, side 0 front or 1 back).
///
/// NPY v1.0 is written by hand: its header is one line of text, and no crate is needed
/// for that.
pub fn write_npy(dir: &Path, scene: &VoxelScene, solution: &Solution) -> Result<()> {
    check_npy_dir(dir)?;
    check_solution(dir, scene, solution)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut rows: Vec<(usize, usize)> = Vec::new();
    for (i, v) in scene.voxels.iter().enumerate() {
        if exported(scene, i) {
            rows.push((i, 0));
            if v.two_sided() {
                rows.push((i, 1));
            }
        }
    }
    let n = rows.len();
    let f32_rows = |f: &dyn Fn(usize, usize) -> [f32; 3]| -> Vec<u8> {
        rows.iter()
            .flat_map(|&(i, s)| f(i, s).into_iter().flat_map(f32::to_le_bytes))
            .collect()
    };
    let arrays: [(&str, &str, usize, Vec<u8>); 5] = [
        (
            NPY_FILES[0],
            "<f4",
            3,
            f32_rows(&|i, _| scene.grid.center(scene.voxels[i].pos).as_vec3().to_array()),
        ),
        (
            NPY_FILES[1],
            "<f4",
            3,
            f32_rows(&|i, s| scene.voxels[i].side_normal(s).to_array()),
        ),
        (
            NPY_FILES[2],
            "<f4",
            3,
            f32_rows(&|i, s| solution.radiosity[2 * i + s]),
        ),
        (
            NPY_FILES[3],
            "<f4",
            3,
            f32_rows(&|i, s| solution.irradiance[2 * i + s]),
        ),
        (
            NPY_FILES[4],
            "<u4",
            2,
            rows.iter()
                .flat_map(|&(i, s)| [i as u32, s as u32].into_iter().flat_map(u32::to_le_bytes))
                .collect(),
        ),
    ];
    for (name, descr, columns, data) in arrays {
        let header = npy_header(descr, [n, columns]);
        write_atomic(&dir.join(name), |w| {
            w.write_all(&header)?;
            w.write_all(&data)
        })?;
    }
    Ok(())
}

/// Check that [`write_npy`] can use `dir`: it is a directory or can be made one (its
/// parent exists). An input error otherwise, for the early checks of a long run.
pub fn check_npy_dir(dir: &Path) -> Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if dir.exists() {
        return Err(Error::input(format!(
            "{}: exists and is not a directory",
            dir.display()
        )));
    }
    // Created by the run: its parent must exist, as for any output file.
    crate::base::files::check_output_path(dir).map(drop)
}

/// An NPY v1.0 header for a C-order array of `shape` and dtype `descr`, padded so the
/// data starts on a 64-byte boundary.
pub fn npy_header(descr: &str, shape: [usize; 2]) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': ({}, {}), }}",
        shape[0], shape[1]
    );
    // Magic (6) + version (2) + length (2) + dict + padding + newline.
    let unpadded = 10 + dict.len() + 1;
    let len = unpadded.next_multiple_of(64) - 10;
    let mut header = Vec::with_capacity(10 + len);
    header.extend_from_slice(b"\x93NUMPY\x01\x00");
    header.extend_from_slice(&(len as u16).to_le_bytes());
    header.extend_from_slice(dict.as_bytes());
    header.resize(10 + len - 1, b' ');
    header.push(b'\n');
    header
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::grid::Grid;
    use crate::scene::Material;
    use crate::transport::options::SolveOptions;
    use crate::transport::progress::NoProgress;
    use crate::transport::solve::solve;
    use crate::voxels::model::{NO_MATERIAL, Voxel};

    /// One-sided +y voxels at `positions`; voxel `k` has radiosity `(k, k, k)` on both sides.
    fn scene_of(dims: [u32; 3], positions: &[[u32; 3]]) -> (VoxelScene, Solution) {
        let voxels = positions
            .iter()
            .map(|&pos| Voxel {
                pos,
                normal: Vec3::Y,
                plane: 0,
                material: [0, NO_MATERIAL],
                area: [1.0, 0.0],
            })
            .collect();
        let grid = Grid {
            origin: DVec3::new(-1.0, 2.0, 0.0),
            voxel_size: 0.5,
            dims,
        };
        let materials = vec![Material {
            name: "m".into(),
            reflectance: [0.5; 3],
            emission: [0.0; 3],
        }];
        let scene = VoxelScene::new(grid, voxels, materials);
        let n = scene.voxels.len();
        let solution = Solution {
            radiosity: (0..2 * n).map(|k| [(k / 2) as f32; 3]).collect(),
            irradiance: (0..2 * n).map(|k| [k as f32, 0.0, 1.0]).collect(),
            ..Solution::default()
        };
        (scene, solution)
    }

    #[test]
    fn formats_by_extension() {
        assert_eq!(
            VoxelFormat::from_path(Path::new("a/b.VOX")).unwrap(),
            VoxelFormat::Vox
        );
        assert_eq!(
            VoxelFormat::from_path(Path::new("b.gltf")).unwrap(),
            VoxelFormat::Gltf
        );
        let err = VoxelFormat::from_path(Path::new("b.obj")).unwrap_err();
        assert!(err.is_input() && err.to_string().contains(".vox"), "{err}");
        assert!(VoxelFormat::from_path(Path::new("noext")).is_err());
        assert_eq!(
            MeshFormat::from_path(Path::new("m.glb")).unwrap(),
            MeshFormat::Glb
        );
        assert!(MeshFormat::from_path(Path::new("m.vox")).is_err());
    }

    #[test]
    fn quantize_keeps_few_colours_and_cuts_many() {
        let few = [[1, 2, 3], [9, 9, 9], [1, 2, 3]];
        let (palette, index) = quantize(&few, 255);
        assert_eq!(palette.len(), 2);
        assert_eq!(index.iter().map(|&k| palette[k]).collect::<Vec<_>>(), few);

        let many: Vec<[u8; 3]> = (0..4096u32)
            .map(|k| {
                [
                    (k % 16 * 16) as u8,
                    (k / 16 % 16 * 16) as u8,
                    (k / 256 * 16) as u8,
                ]
            })
            .collect();
        let (palette, index) = quantize(&many, 255);
        assert!(
            palette.len() <= 255 && palette.len() > 200,
            "{}",
            palette.len()
        );
        // Each colour maps to a close entry, and the result does not depend on order.
        for (c, &k) in many.iter().zip(&index) {
            let d = (0..3).map(|ch| (i32::from(c[ch]) - i32::from(palette[k][ch])).abs());
            assert!(d.max().unwrap() <= 48, "{c:?} -> {:?}", palette[k]);
        }
        let mut reversed = many.clone();
        reversed.reverse();
        let (again, _) = quantize(&reversed, 255);
        assert_eq!(again, palette);
    }

    /// World voxel positions of a `.vox`, as MagicaVoxel places its models.
    fn vox_world(data: &dot_vox::DotVoxData) -> Vec<([i64; 3], u8)> {
        let mut out = Vec::new();
        let dot_vox::SceneNode::Group { children, .. } = &data.scenes[1] else {
            panic!("node 1 is not a group");
        };
        for &t in children {
            let dot_vox::SceneNode::Transform { frames, child, .. } = &data.scenes[t as usize]
            else {
                panic!("not a transform");
            };
            let offset: Vec<i64> = frames[0].attributes["_t"]
                .split(' ')
                .map(|s| s.parse().unwrap())
                .collect();
            let dot_vox::SceneNode::Shape { models, .. } = &data.scenes[*child as usize] else {
                panic!("not a shape");
            };
            let model = &data.models[models[0].model_id as usize];
            let size = [model.size.x, model.size.y, model.size.z].map(i64::from);
            for v in &model.voxels {
                let local = [v.x, v.y, v.z].map(i64::from);
                out.push(([0, 1, 2].map(|a| offset[a] + local[a] - size[a] / 2), v.i));
            }
        }
        out.sort();
        out
    }

    #[test]
    fn vox_round_trip_across_models() {
        // 600 voxels wide: three models along x.
        let positions = [[0, 0, 0], [1, 0, 0], [300, 3, 1], [599, 1, 3]];
        let (scene, solution) = scene_of([600, 4, 4], &positions);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.vox");
        write_vox(&path, &scene, &solution, &Display::default()).unwrap();
        let data = dot_vox::load_bytes(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(data.models.len(), 3);
        assert!(data.models.iter().all(|m| m.size.x <= 256));
        assert_eq!(data.models.iter().map(|m| m.voxels.len()).sum::<usize>(), 4);
        let world = vox_world(&data);
        // Expected: (x, -z, y) turned, centred in x and y by half the turned dims.
        let mut expected: Vec<[i64; 3]> = positions
            .iter()
            .map(|&p| {
                let q = vox_position([600, 4, 4], p).map(i64::from);
                [q[0] - 300, q[1] - 2, q[2]]
            })
            .collect();
        expected.sort();
        assert_eq!(world.iter().map(|w| w.0).collect::<Vec<_>>(), expected);
        // Voxel k has radiosity k: distinct colours, the brightest the last voxel.
        let used: std::collections::HashSet<u8> = world.iter().map(|w| w.1).collect();
        assert_eq!(used.len(), 4);
        assert!(data.palette.len() >= 4);
        let lum = |i: u8| {
            let c = data.palette[i as usize];
            u32::from(c.r) + u32::from(c.g) + u32::from(c.b)
        };
        let colour_at = |p: [u32; 3]| {
            let q = vox_position([600, 4, 4], p).map(i64::from);
            let key = [q[0] - 300, q[1] - 2, q[2]];
            world.iter().find(|w| w.0 == key).unwrap().1
        };
        assert!(lum(colour_at([599, 1, 3])) > lum(colour_at([1, 0, 0])));
        assert!(lum(colour_at([1, 0, 0])) > lum(colour_at([0, 0, 0])));
    }

    #[test]
    fn vox_palette_has_at_most_255_colours() {
        // 400 voxels of 400 different brightnesses.
        let positions: Vec<[u32; 3]> = (0..400).map(|k| [k % 20, k / 20, 0]).collect();
        let (scene, mut solution) = scene_of([20, 20, 1], &positions);
        for (k, b) in solution.radiosity.iter_mut().enumerate() {
            *b = [k as f32 * 0.01, 1.0, 0.5];
        }
        let data = vox_data(&scene, &solution, &Display::default());
        let mut bytes = Vec::new();
        data.write_vox(&mut bytes).unwrap();
        let back = dot_vox::load_bytes(&bytes).unwrap();
        let voxels: Vec<_> = back.models.iter().flat_map(|m| &m.voxels).collect();
        assert_eq!(voxels.len(), 400);
        let used: std::collections::HashSet<u8> = voxels.iter().map(|v| v.i).collect();
        assert!(used.len() <= 255 && used.len() > 100, "{}", used.len());
        assert!(voxels.iter().all(|v| v.i < 255));
    }

    #[test]
    fn gltf_faces_of_a_small_scene() {
        // Two neighbours (10 exposed faces) and one voxel alone (6).
        let (scene, solution) = scene_of([4, 4, 4], &[[0, 0, 0], [1, 0, 0], [3, 3, 3]]);
        let dir = tempfile::tempdir().unwrap();
        for (name, kind) in [("s.glb", GltfKind::Glb), ("s.gltf", GltfKind::Json)] {
            let path = dir.path().join(name);
            write_gltf(&path, &scene, &solution, kind, &Display::default()).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            if kind == GltfKind::Glb {
                assert_eq!(&bytes[..4], b"glTF");
                assert_eq!(bytes.len() % 4, 0);
            }
            let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
            assert_eq!(doc.meshes().count(), 1);
            let mesh = doc.meshes().next().unwrap();
            let prim = mesh.primitives().next().unwrap();
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            let colours: Vec<[f32; 3]> = reader.read_colors(0).unwrap().into_rgb_f32().collect();
            let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
            let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
            assert_eq!(positions.len(), 16 * 4);
            assert_eq!(colours.len(), positions.len());
            assert_eq!(normals.len(), positions.len());
            assert_eq!(indices.len(), 16 * 6);
            assert!(indices.iter().all(|&i| (i as usize) < positions.len()));
            // Inside the grid: origin (-1, 2, 0), 4 voxels of 0.5.
            for p in &positions {
                assert!((-1.0..=1.0).contains(&p[0]), "{p:?}");
                assert!((2.0..=4.0).contains(&p[1]), "{p:?}");
                assert!((0.0..=2.0).contains(&p[2]), "{p:?}");
            }
            // Every triangle winds counter-clockwise around its normal.
            for t in indices.chunks(3) {
                let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(positions[t[k] as usize]));
                let n = Vec3::from(normals[t[0] as usize]);
                assert!((b - a).cross(c - a).dot(n) > 0.0);
            }
            // The top face of voxel 2 (radiosity 2) is lit, its bottom (back side) black.
            let top = (0..positions.len())
                .find(|&k| normals[k] == [0.0, 1.0, 0.0] && positions[k][1] == 4.0)
                .unwrap();
            let expected = 2.0 / std::f32::consts::PI;
            assert!(
                (colours[top][0] - expected).abs() < 1e-6,
                "{:?}",
                colours[top]
            );
            let bottom = (0..positions.len())
                .find(|&k| normals[k] == [0.0, -1.0, 0.0] && positions[k][1] == 3.5)
                .unwrap();
            assert_eq!(colours[bottom], [0.0; 3]);
        }
    }

    #[test]
    fn baked_cornell_floor_is_brighter_under_the_light() {
        let mut scene = Scene::builtin("cornell").unwrap();
        scene.settings.resolution = 24;
        let voxels = crate::voxels::voxelize::voxelize(&scene, 24).unwrap();
        let solution = solve(&voxels, &SolveOptions::new(200, 2), &NoProgress).unwrap();
        let mesh = bake_mesh(&scene, &voxels, &solution, 1.0);
        assert_eq!(mesh.unmatched, 0);
        assert!(mesh.indices.len() > 3 * scene.triangles.len());
        assert!(
            mesh.indices
                .iter()
                .all(|&i| (i as usize) < mesh.positions.len())
        );
        assert!(
            mesh.radiosity
                .iter()
                .flatten()
                .all(|c| c.is_finite() && *c >= 0.0)
        );
        // Floor vertices: y = 0, facing up, not under the blocks (which stand on it and
        // leave it dark). The light is over (278, 280).
        let footprints = [
            [[130.0, 65.0], [82.0, 225.0], [240.0, 272.0], [290.0, 114.0]],
            [
                [423.0, 247.0],
                [265.0, 296.0],
                [314.0, 456.0],
                [472.0, 406.0],
            ],
        ];
        let voxel = voxels.grid.voxel_size as f32;
        let under_block = |x: f32, z: f32| {
            footprints.iter().any(|quad: &[[f32; 2]; 4]| {
                (0..4).all(|e| {
                    let ([ax, az], [bx, bz]) = (quad[e], quad[(e + 1) % 4]);
                    let (ex, ez) = (bx - ax, bz - az);
                    // Both quads turn clockwise in (x, z): inside is where this is positive.
                    let cross = (ex * (az - z) - ez * (ax - x)) / (ex * ex + ez * ez).sqrt();
                    cross > -1.5 * voxel
                })
            })
        };
        assert!(under_block(200.0, 150.0) && under_block(370.0, 350.0));
        assert!(!under_block(500.0, 100.0) && !under_block(50.0, 500.0));
        let floor: Vec<usize> = (0..mesh.positions.len())
            .filter(|&k| {
                let p = mesh.positions[k];
                p[1] == 0.0 && mesh.normals[k][1] > 0.99 && !under_block(p[0], p[2])
            })
            .collect();
        assert!(floor.len() > 100, "{}", floor.len());
        let mean = |keep: &dyn Fn(f32) -> bool| {
            let sel: Vec<f32> = floor
                .iter()
                .filter(|&&k| {
                    let p = mesh.positions[k];
                    keep(((p[0] - 278.0).powi(2) + (p[2] - 280.0).powi(2)).sqrt())
                })
                .map(|&k| mesh.radiosity[k].iter().sum::<f32>())
                .collect();
            assert!(!sel.is_empty());
            sel.iter().sum::<f32>() / sel.len() as f32
        };
        let near = mean(&|d| d < 120.0);
        let far = mean(&|d| d > 300.0);
        assert!(near > 1.3 * far, "near {near}, far {far}");
        let dark: Vec<_> = floor
            .iter()
            .filter(|&&k| mesh.radiosity[k].iter().sum::<f32>() <= 0.0)
            .map(|&k| mesh.positions[k])
            .collect();
        assert!(dark.is_empty(), "unlit floor vertices: {dark:?}");

        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.ply");
        write_baked_mesh(&path, &mesh, &Display::default()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        assert!(text.contains(&format!("element vertex {}\n", mesh.positions.len())));
        assert!(text.contains(&format!("element face {}\n", mesh.indices.len() / 3)));
        let body = bytes.len() - (text.find("end_header\n").unwrap() + 11);
        assert_eq!(
            body,
            mesh.positions.len() * 39 + mesh.indices.len() / 3 * 13
        );
    }

    /// Parse an NPY v1.0 file: (descr, shape, data).
    fn parse_npy(bytes: &[u8]) -> (String, Vec<usize>, &[u8]) {
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
        assert!(header.ends_with('\n'));
        assert!(header.contains("'fortran_order': False"));
        let descr = header.split("'descr': '").nth(1).unwrap();
        let descr = descr[..descr.find('\'').unwrap()].to_string();
        let shape = header.split("'shape': (").nth(1).unwrap();
        let shape = shape[..shape.find(')').unwrap()]
            .split(',')
            .filter(|s| !s.trim().is_empty())
            .map(|s| s.trim().parse().unwrap())
            .collect();
        (descr, shape, &bytes[10 + len..])
    }

    #[test]
    fn npy_arrays_read_back() {
        let (mut scene, solution) = scene_of([4, 4, 4], &[[0, 0, 0], [1, 0, 0], [3, 3, 3]]);
        scene.voxels[1].material[1] = 0; // two-sided: two rows
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("arrays");
        write_npy(&out, &scene, &solution).unwrap();
        let read = |name: &str| std::fs::read(out.join(name)).unwrap();
        let floats = |data: &[u8]| -> Vec<f32> {
            data.chunks(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        let bytes = read("positions.npy");
        let (descr, shape, data) = parse_npy(&bytes);
        assert_eq!((descr.as_str(), shape), ("<f4", vec![4, 3]));
        // Voxel (1, 0, 0): centre (-1, 2, 0) + 1.5 * 0.5, 0.25, 0.25.
        assert_eq!(floats(data)[3..6], [-0.25, 2.25, 0.25]);
        let bytes = read("normals.npy");
        let (_, _, data) = parse_npy(&bytes);
        assert_eq!(floats(data)[6..9], [0.0, -1.0, 0.0]);
        let bytes = read("irradiance.npy");
        let (_, _, data) = parse_npy(&bytes);
        assert_eq!(floats(data)[6..9], [3.0, 0.0, 1.0]);
        let bytes = read("voxel_side.npy");
        let (descr, shape, data) = parse_npy(&bytes);
        assert_eq!((descr.as_str(), shape), ("<u4", vec![4, 2]));
        let ints: Vec<u32> = data
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(ints, [0, 0, 1, 0, 1, 1, 2, 0]);
        assert_eq!(read("radiosity.npy").len(), 128 + 4 * 3 * 4);

        std::fs::write(dir.path().join("file"), b"x").unwrap();
        assert!(
            check_npy_dir(&dir.path().join("file"))
                .unwrap_err()
                .is_input()
        );
        assert!(
            check_npy_dir(&dir.path().join("no/such"))
                .unwrap_err()
                .is_input()
        );
    }

    #[test]
    fn base64_matches_the_standard() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn baked_colours_follow_the_tone_curve() {
        use crate::output::display::ToneCurve;
        let pi = std::f32::consts::PI;
        // Radiance 0.5 and 4 (over white): clamp clips the second, the curves do not.
        let (mid, hot) = ([0.5 * pi; 3], [4.0 * pi; 3]);
        let clamp = Display::default();
        let aces = Display::new(0.0, ToneCurve::Aces);
        let reinhard = Display::new(0.0, ToneCurve::Reinhard);
        assert_eq!(display_colour(hot, &clamp), [255; 3]);
        assert!(display_colour(hot, &reinhard)[0] < 255);
        assert_ne!(display_colour(mid, &aces), display_colour(mid, &clamp));
        // glTF colours: linear, tone-mapped into [0, 1], the 8-bit ones their encoding.
        for d in [clamp, aces, reinhard] {
            let l = linear_colour(hot, &d);
            assert!(l.iter().all(|c| (0.0..=1.0).contains(c)));
            let encoded = (crate::base::colour::srgb_encode(l[0]) * 255.0).round() as u8;
            assert_eq!(encoded, display_colour(hot, &d)[0]);
        }
        assert_eq!(linear_colour([f32::NAN; 3], &aces), [0.0; 3]);
    }
}
