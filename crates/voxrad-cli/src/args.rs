//! The command line's arguments: every subcommand and flag, as clap derives them, and the
//! checks that need no scene.

use std::path::PathBuf;

use clap::builder::TypedValueParser as _;
use clap::{Args, Parser, Subcommand, ValueEnum};
use voxrad::output::background::Background;
use voxrad::output::display::ToneCurve;
use voxrad::output::lightmap::LightmapQuantity;
use voxrad::output::render::Look;
use voxrad::transport::options::Scheme;

use crate::bench;
use crate::input;

/// Global diffuse illumination of voxel scenes by discrete radiosity.
#[derive(Debug, Parser)]
#[command(name = "voxrad", version, arg_required_else_help = true)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Solve a scene and render it from its camera to PNG (and optionally EXR).
    Render(RenderArgs),
    /// Solve a scene and write the lit voxels: PLY point cloud, MagicaVoxel .vox or glTF;
    /// optionally also the scene's triangles with baked lighting, and NumPy arrays.
    Solve(SolveArgs),
    /// Write the outputs of a solve kept with --light-groups in a checkpoint, with its
    /// groups' light scaled, tinted or off: no new solve.
    Relight(RelightArgs),
    /// List the built-in scenes.
    Scenes,
    /// Run a fixed suite of solves and print their speed and memory as a table.
    Bench(bench::BenchArgs),
    /// One row of `voxrad bench`, run in a child process so its memory is its own.
    #[command(hide = true)]
    BenchRow(bench::RowArgs),
}

/// Options shared by `render` and `solve`.
#[derive(Debug, Args)]
pub(crate) struct Common {
    /// Scene file (TOML) or built-in scene name (see `voxrad scenes`).
    #[arg(default_value = "cornell")]
    pub(crate) scene: String,
    /// Voxels along the longest side of the scene bounds [default: the scene's].
    #[arg(long, value_name = "N")]
    pub(crate) resolution: Option<u32>,
    /// At least this many sphere directions [default: the scene's].
    #[arg(long, value_name = "D")]
    pub(crate) directions: Option<u32>,
    /// At least this many sphere directions for the light reflected twice or more, fewer
    /// than --directions: it is smooth, so a coarser sphere carries it at a fraction of
    /// the cost; the first two bounces keep --directions [default: the scene's `[solver]
    /// later_directions`, else every bounce uses --directions]. Not with --conserve.
    #[arg(long, value_name = "D2")]
    pub(crate) later_directions: Option<u32>,
    /// Light bounces (Jacobi iterations) [default: the scene's].
    #[arg(long, value_name = "K")]
    pub(crate) bounces: Option<u32>,
    /// How light travels: `direct` gathers small emitters' light exactly by shadow rays
    /// and sends only reflected light along the directions (no streaks from small lights);
    /// `plain` is the seed's method, every light along the directions.
    #[arg(long, value_enum, value_name = "SCHEME", default_value = "direct")]
    pub(crate) directions_scheme: DirectionsScheme,
    /// With `--directions-scheme direct`: shadow rays from each voxel side towards the
    /// emitters (more: less noise in soft shadows, cost linear in it).
    #[arg(long, value_name = "N", default_value_t = voxrad::transport::options::DEFAULT_SHADOW_RAYS,
          value_parser = clap::value_parser!(u32).range(1..=voxrad::base::limits::MAX_SHADOW_RAYS as i64))]
    pub(crate) shadow_rays: u32,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "T")]
    pub(crate) threads: Option<usize>,
    /// Balance the transport so every surface's light lands, in total, on exactly its
    /// area's worth of receivers: exact energy conservation, at the price of seven passes
    /// over the directions [default: the scene's `[solver] conserve`, else off].
    #[arg(long)]
    pub(crate) conserve: bool,
    /// Exposure of the display colours (PNG, PLY, .vox, glTF), in stops (+1 doubles the
    /// brightness).
    #[arg(
        long,
        value_name = "EV",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub(crate) exposure: f32,
    /// Tone curve from the exposed radiance to the display colours: clamp (proportional,
    /// clipped at white), reinhard (x / (1 + x) per channel, never clips) or aces (the
    /// Narkowicz filmic fit).
    #[arg(
        long,
        value_name = "CURVE",
        default_value = "clamp",
        value_parser = clap::builder::PossibleValuesParser::new(["clamp", "reinhard", "aces"])
            .map(|s| s.parse::<ToneCurve>().expect("a listed curve"))
    )]
    pub(crate) tone_map: ToneCurve,
    /// Also write run statistics (sizes, timings, memory, flux per bounce) as JSON.
    #[arg(long, value_name = "FILE")]
    pub(crate) stats: Option<PathBuf>,
    /// Save the solver state to FILE after every bounce (atomically), so that an
    /// interrupted run can go on with --resume.
    #[arg(long, value_name = "FILE")]
    pub(crate) checkpoint: Option<PathBuf>,
    /// Go on from a checkpoint written by --checkpoint for the same scene, resolution,
    /// directions and --conserve, up to --bounces.
    #[arg(long, value_name = "FILE")]
    pub(crate) resume: Option<PathBuf>,
    /// Refuse a run whose estimated memory is above SIZE: bytes, or a number with K, M, G
    /// or T (powers of 1024), e.g. 512M, 8G [default: 80 % of the physical memory].
    #[arg(long, value_name = "SIZE", value_parser = voxrad::pipeline::parse_size)]
    pub(crate) max_memory: Option<u64>,
    /// Refuse a voxelisation of more than N surface voxels: checked on an estimate before
    /// voxelising, and on the exact count before the solver allocates.
    #[arg(long, value_name = "N")]
    pub(crate) max_voxels: Option<u64>,
    /// Stop once a bounce changes the total flux by less than this fraction of it (e.g.
    /// 1e-3); the bounce count becomes a limit, 1000 unless --bounces is given.
    #[arg(long, value_name = "T", value_parser = parse_tolerance)]
    pub(crate) tolerance: Option<f64>,
    /// Add an estimate of the bounces not computed to the result: the last bounce's
    /// increment continued as a geometric series (ratio measured from the last two).
    #[arg(long)]
    pub(crate) remainder: bool,
    /// Keep the light of each light group (the scene's `[[lights]]`, the emitters no group
    /// lists, the sky, the sun) apart, in the outputs and the checkpoint, to relight later
    /// with `voxrad relight`.
    #[arg(long)]
    pub(crate) light_groups: bool,
    /// Compute the ambient occlusion instead of the lighting: each voxel side's
    /// cosine-weighted fraction of the hemisphere through which nothing is seen, from the
    /// same lines, in one pass; every output carries it in place of the radiosity (colours
    /// grey, 1 white).
    #[arg(long)]
    pub(crate) ao: bool,
    /// With --ao: surfaces farther than D along a line (scene units) count as open, as
    /// a bake's occlusion distance [default: any surface occludes].
    #[arg(long, value_name = "D", requires = "ao")]
    pub(crate) ao_distance: Option<f64>,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    pub(crate) quiet: bool,
}

#[derive(Debug, Args)]
pub(crate) struct RenderArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// Output PNG [default: <scene name>.png in the current directory].
    #[arg(short, long, value_name = "FILE")]
    pub(crate) output: Option<PathBuf>,
    /// Also write the linear radiance as OpenEXR (with --false-color: the irradiance).
    #[arg(long, value_name = "FILE")]
    pub(crate) exr: Option<PathBuf>,
    /// Draw each visible voxel's irradiance (W/m², mean of the RGB bands) through the
    /// viridis colour map, with a colour bar at the right edge, instead of the lit scene.
    #[arg(long, alias = "false-colour")]
    pub(crate) false_color: bool,
    /// Irradiance at the top of the false-colour scale, W/m² [default: the 99th
    /// percentile of the visible irradiance].
    #[arg(long, value_name = "W", requires = "false_color")]
    pub(crate) scale_max: Option<f32>,
    /// False-colour scale in log10 over three decades below the maximum, not linear from 0.
    #[arg(long, requires = "false_color")]
    pub(crate) log_scale: bool,
    /// Image width in pixels [default: the camera's; keeps its aspect if only one is given].
    #[arg(long, value_name = "PX")]
    pub(crate) width: Option<u32>,
    /// Image height in pixels [default: the camera's].
    #[arg(long, value_name = "PX")]
    pub(crate) height: Option<u32>,
    /// How the image is drawn: `smooth` traces the scene's triangles and interpolates the
    /// radiosity from the voxels of each surface; `voxels` shows every voxel side as a
    /// flat square [default: smooth, or voxels for scenes with voxel solids].
    #[arg(long, value_enum, value_name = "LOOK")]
    pub(crate) look: Option<LookArg>,
    /// Samples per pixel, 1 to 256, averaged (anti-aliasing; 1 = one ray through each
    /// pixel centre).
    #[arg(
        long,
        value_name = "N",
        default_value_t = voxrad::output::render::DEFAULT_PIXEL_SAMPLES,
        value_parser = clap::value_parser!(u32).range(1..=i64::from(voxrad::base::limits::MAX_PIXEL_SAMPLES))
    )]
    pub(crate) samples: u32,
    /// What rays that leave the scene show: `R,G,B` (linear radiance, drawn through
    /// --exposure and --tone-map like the scene) or `transparent` (a PNG with alpha; the
    /// EXR gets an alpha channel, its colours premultiplied) [default: the scene's sky,
    /// black without one].
    #[arg(long, value_name = "COLOUR", conflicts_with = "false_color",
          value_parser = |s: &str| Background::parse(s).map_err(|e| e.to_string()))]
    pub(crate) background: Option<Background>,
}

/// `--directions-scheme`: the library's [`Scheme`], spelled for the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum DirectionsScheme {
    Direct,
    Plain,
}

impl From<DirectionsScheme> for Scheme {
    fn from(scheme: DirectionsScheme) -> Scheme {
        match scheme {
            DirectionsScheme::Direct => Scheme::Direct,
            DirectionsScheme::Plain => Scheme::Plain,
        }
    }
}

/// `--look`: the library's [`Look`], spelled for the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum LookArg {
    Smooth,
    Voxels,
}

impl From<LookArg> for Look {
    fn from(look: LookArg) -> Look {
        match look {
            LookArg::Smooth => Look::Smooth,
            LookArg::Voxels => Look::Voxels,
        }
    }
}

/// `--lightmap-quantity`: the library's [`LightmapQuantity`], spelled for the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum QuantityArg {
    Radiosity,
    Irradiance,
}

impl From<QuantityArg> for LightmapQuantity {
    fn from(quantity: QuantityArg) -> LightmapQuantity {
        match quantity {
            QuantityArg::Radiosity => LightmapQuantity::Radiosity,
            QuantityArg::Irradiance => LightmapQuantity::Irradiance,
        }
    }
}

#[derive(Debug, Args)]
pub(crate) struct SolveArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// Output file; its extension picks the format: .ply (point cloud), .vox
    /// (MagicaVoxel, lit palette), .glb or .gltf (voxel faces with vertex colours)
    /// [default: <scene name>.ply in the current directory].
    #[arg(short, long, value_name = "FILE")]
    pub(crate) output: Option<PathBuf>,
    /// Write an ASCII PLY instead of binary little-endian (PLY output only).
    #[arg(long)]
    pub(crate) ascii: bool,
    /// Also write the scene's triangles, subdivided to about a voxel, with the radiosity
    /// baked into each vertex: .ply, .glb or .gltf.
    #[arg(long, value_name = "FILE")]
    pub(crate) baked_mesh: Option<PathBuf>,
    /// Also bake lightmaps into DIR (created if missing): for every part of each mesh
    /// object (an OBJ or glTF material), <file>-<part>.exr (linear, W/m²) and .png
    /// (display colours), on the file's own texture coordinates (glTF TEXCOORD_1, else
    /// TEXCOORD_0; OBJ vt) or a generated atlas, and lightmaps.glb showing them.
    #[arg(long, value_name = "DIR")]
    pub(crate) lightmap: Option<PathBuf>,
    /// Texels a side of each lightmap (a generated atlas is cropped to what it uses).
    #[arg(long, value_name = "N", requires = "lightmap",
          default_value_t = voxrad::output::lightmap::DEFAULT_LIGHTMAP_SIZE,
          value_parser = clap::value_parser!(u32).range(
              i64::from(voxrad::base::limits::MIN_LIGHTMAP_SIZE)
                  ..=i64::from(voxrad::base::limits::MAX_LIGHTMAP_SIZE)))]
    pub(crate) lightmap_size: u32,
    /// What the lightmaps hold: radiosity (the light a surface sends out, its colour
    /// included: what it looks like) or irradiance (the light arriving, for engines that
    /// multiply it by the surface's albedo).
    #[arg(
        long,
        value_enum,
        value_name = "QUANTITY",
        requires = "lightmap",
        default_value = "radiosity"
    )]
    pub(crate) lightmap_quantity: QuantityArg,
    /// Also write per voxel side NumPy arrays into DIR (created if missing):
    /// positions.npy, normals.npy, radiosity.npy, irradiance.npy, voxel_side.npy,
    /// material.npy, area.npy.
    #[arg(long, value_name = "DIR")]
    pub(crate) npy: Option<PathBuf>,
    /// Also read the radiosity and irradiance at the points of FILE (JSON: a list of
    /// {"name", "point": [x, y, z], "normal": [x, y, z]}) and write them to --probes-out.
    #[arg(long, value_name = "FILE", requires = "probes_out")]
    pub(crate) probes: Option<PathBuf>,
    /// Where --probes writes the values read (JSON).
    #[arg(long, value_name = "FILE", requires = "probes")]
    pub(crate) probes_out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub(crate) struct RelightArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// The checkpoint of `voxrad solve|render SCENE --light-groups --checkpoint FILE`,
    /// solved with the same resolution, directions, --conserve and directions scheme.
    #[arg(value_name = "CHECKPOINT")]
    pub(crate) state: Option<PathBuf>,
    /// Multiply a group's light by F (repeatable; e.g. `--scale lamps=2`).
    #[arg(long, value_name = "GROUP=F", value_parser = parse_scale)]
    pub(crate) scale: Vec<(String, f32)>,
    /// Multiply a group's light per channel (repeatable; e.g. `--tint sky=0.8,0.9,1.0`).
    #[arg(long, value_name = "GROUP=R,G,B", value_parser = parse_tint)]
    pub(crate) tint: Vec<(String, [f32; 3])>,
    /// Turn a group's light off (repeatable).
    #[arg(long, value_name = "GROUP")]
    pub(crate) off: Vec<String>,
    /// Output file, repeatable; its extension picks what is written: .png or .exr (the
    /// image from the scene's camera, as `voxrad render`), .ply, .vox, .glb or .gltf (the
    /// lit voxels, as `voxrad solve`).
    #[arg(short, long, value_name = "FILE", required = true)]
    pub(crate) output: Vec<PathBuf>,
    /// Write an ASCII PLY instead of binary little-endian.
    #[arg(long)]
    pub(crate) ascii: bool,
    /// Image width in pixels [default: the camera's].
    #[arg(long, value_name = "PX")]
    pub(crate) width: Option<u32>,
    /// Image height in pixels [default: the camera's].
    #[arg(long, value_name = "PX")]
    pub(crate) height: Option<u32>,
    /// How images are drawn (as `voxrad render --look`).
    #[arg(long, value_enum, value_name = "LOOK")]
    pub(crate) look: Option<LookArg>,
    /// Samples per pixel of images, 1 to 256.
    #[arg(
        long,
        value_name = "N",
        default_value_t = voxrad::output::render::DEFAULT_PIXEL_SAMPLES,
        value_parser = clap::value_parser!(u32).range(1..=i64::from(voxrad::base::limits::MAX_PIXEL_SAMPLES))
    )]
    pub(crate) samples: u32,
    /// What images show where rays leave the scene (as `voxrad render --background`)
    /// [default: the relit scene's sky, black without one].
    #[arg(long, value_name = "COLOUR",
          value_parser = |s: &str| Background::parse(s).map_err(|e| e.to_string()))]
    pub(crate) background: Option<Background>,
}

/// `GROUP=F` of `--scale`.
fn parse_scale(s: &str) -> Result<(String, f32), String> {
    let (name, f) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected GROUP=FACTOR"))?;
    match f.trim().parse::<f32>() {
        Ok(f) if f.is_finite() && f >= 0.0 => Ok((name.to_string(), f)),
        _ => Err(format!("{s:?}: the factor must be a number at least 0")),
    }
}

/// `GROUP=R,G,B` of `--tint`.
fn parse_tint(s: &str) -> Result<(String, [f32; 3]), String> {
    let (name, rgb) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected GROUP=R,G,B"))?;
    let values: Vec<f32> = rgb
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?}: expected three numbers R,G,B"))?;
    match values[..] {
        [r, g, b] if values.iter().all(|c| c.is_finite() && *c >= 0.0) => {
            Ok((name.to_string(), [r, g, b]))
        }
        _ => Err(format!("{s:?}: expected three numbers at least 0, R,G,B")),
    }
}

impl Common {
    /// Checks of the flags that need no scene: they fail at once rather than after voxelising.
    pub(crate) fn validate(&self) -> anyhow::Result<()> {
        positive("--resolution", self.resolution)?;
        positive("--directions", self.directions)?;
        positive("--threads", self.threads)?;
        if !self.exposure.is_finite() {
            return Err(input("--exposure: must be a finite number"));
        }
        // Fail at once rather than after voxelising; the file's contents are checked later.
        if let Some(path) = &self.resume {
            if !path.is_file() {
                return Err(input(format!(
                    "--resume: {}: no such checkpoint file",
                    path.display()
                )));
            }
        }
        Ok(())
    }
}

/// Reject an explicit 0 for a count that must be at least 1.
pub(crate) fn positive<T: Default + PartialEq>(flag: &str, value: Option<T>) -> anyhow::Result<()> {
    if value.is_some_and(|v| v == T::default()) {
        return Err(input(format!("{flag}: must be at least 1")));
    }
    Ok(())
}

pub(crate) fn parse_tolerance(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 && t < 1.0 => Ok(t),
        _ => Err(format!("must be a number in (0, 1), got {s:?}")),
    }
}
