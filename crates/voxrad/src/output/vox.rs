//! The lit voxels as a MagicaVoxel `.vox`: the lit colours in the palette (at most 255,
//! by median cut), split into models of at most 256³ placed by the scene graph.

use std::collections::BTreeMap;
use std::path::Path;

use crate::base::error::{Error, Result};
use crate::base::files::write_atomic;
use crate::output::display::{Display, display_colour};
use crate::output::lookup::{check_solution, exported, voxel_radiosity};
use crate::output::palette::median_cut;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// Largest edge of one MagicaVoxel model.
pub const VOX_MODEL_SIZE: u32 = 256;

/// Where voxel `p` of a grid of `dims` lands in the `.vox` world, before the models'
/// centring: MagicaVoxel is z-up, voxrad's scenes are y-up (as glTF), so the scene is
/// turned a quarter about x: `(x, y, z) -> (x, -z, y)`, shifted to stay non-negative.
pub fn vox_position(dims: [u32; 3], p: [u32; 3]) -> [u32; 3] {
    [p[0], dims[2] - 1 - p[2], p[1]]
}

/// The `.vox` of the exported voxels, each coloured by the radiosity it shows (the mean
/// of its distinct sides) through [`display_colour`] and a palette of at most 255 entries
/// (by median cut).
///
/// The world is cut into models of at most [`VOX_MODEL_SIZE`]³, each placed by an nTRN
/// node under one nGRP, so scenes wider than 256 voxels keep their shape. A model of
/// size `s` translated by `t` holds world voxel `t + v - floor(s / 2)` at `v`, the way
/// MagicaVoxel centres models; the whole scene is centred on the origin in x and y and
/// stands on z = 0.
pub fn vox_data(scene: &VoxelScene, solution: &Solution, display: &Display) -> dot_vox::DotVoxData {
    use dot_vox::{Color, Dict, Frame, Layer, Model, SceneNode, ShapeModel, Size, Voxel};

    let dims = scene.grid().dims;
    let world_dims = [dims[0], dims[2], dims[1]];
    let kept: Vec<usize> = (0..scene.voxels().len())
        .filter(|&i| exported(scene, i))
        .collect();
    let colours: Vec<[u8; 3]> = kept
        .iter()
        .map(|&i| display_colour(voxel_radiosity(scene, solution, i), display))
        .collect();
    let (palette, index) = median_cut(&colours, 255);

    // Voxels by model, models in order of their chunk coordinates (deterministic).
    let mut chunks: BTreeMap<[u32; 3], Vec<Voxel>> = BTreeMap::new();
    for (k, &i) in kept.iter().enumerate() {
        let p = vox_position(dims, scene.voxels()[i].pos);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::testing::scene_of;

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
}
