//! `voxrad`: the command-line front end of the voxrad library.
//!
//! Deliberately thin: it parses arguments, shows progress, maps errors to exit codes
//! (0 ok, 2 bad input, 1 anything else) and calls the library for all real work.

mod bench;
mod progress;

use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::Context as _;
use clap::builder::TypedValueParser as _;
use clap::{Args, Parser, Subcommand, ValueEnum};
use voxrad::output::display::{Display, ToneCurve};
use voxrad::output::falsecolour::FalseColourOptions;
use voxrad::output::image::ImageSize;
use voxrad::output::render::{ImageOptions, Look};
use voxrad::output::stats::{Seconds, Stats};
use voxrad::scene::Scene;
use voxrad::transport::hooks::SolveHooks;
use voxrad::transport::options::{Scheme, SolveOptions};
use voxrad::transport::progress::{NoProgress, Progress};
use voxrad::transport::solution::Solution;
use voxrad::transport::state::SolverState;
use voxrad::voxels::model::VoxelScene;

use crate::progress::Bar;

/// Global diffuse illumination of voxel scenes by discrete radiosity.
#[derive(Debug, Parser)]
#[command(name = "voxrad", version, arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve a scene and render it from its camera to PNG (and optionally EXR).
    Render(RenderArgs),
    /// Solve a scene and write the lit voxels: PLY point cloud, MagicaVoxel .vox or glTF;
    /// optionally also the scene's triangles with baked lighting, and NumPy arrays.
    Solve(SolveArgs),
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
struct Common {
    /// Scene file (TOML) or built-in scene name (see `voxrad scenes`).
    #[arg(default_value = "cornell")]
    scene: String,
    /// Voxels along the longest side of the scene bounds [default: the scene's].
    #[arg(long, value_name = "N")]
    resolution: Option<u32>,
    /// At least this many sphere directions [default: the scene's].
    #[arg(long, value_name = "D")]
    directions: Option<u32>,
    /// Light bounces (Jacobi iterations) [default: the scene's].
    #[arg(long, value_name = "K")]
    bounces: Option<u32>,
    /// How light travels: `direct` gathers small emitters' light exactly by shadow rays
    /// and sends only reflected light along the directions (no streaks from small lights);
    /// `plain` is the seed's method, every light along the directions.
    #[arg(long, value_enum, value_name = "SCHEME", default_value = "direct")]
    directions_scheme: DirectionsScheme,
    /// With `--directions-scheme direct`: shadow rays from each voxel side towards the
    /// emitters (more: less noise in soft shadows, cost linear in it).
    #[arg(long, value_name = "N", default_value_t = voxrad::transport::options::DEFAULT_SHADOW_RAYS,
          value_parser = clap::value_parser!(u32).range(1..=voxrad::base::limits::MAX_SHADOW_RAYS as i64))]
    shadow_rays: u32,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
    /// Balance the transport so every surface's light lands, in total, on exactly its
    /// area's worth of receivers: exact energy conservation, at the price of seven passes
    /// over the directions [default: the scene's `[solver] conserve`, else off].
    #[arg(long)]
    conserve: bool,
    /// Exposure of the display colours (PNG, PLY, .vox, glTF), in stops (+1 doubles the
    /// brightness).
    #[arg(
        long,
        value_name = "EV",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    exposure: f32,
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
    tone_map: ToneCurve,
    /// Also write run statistics (sizes, timings, memory, flux per bounce) as JSON.
    #[arg(long, value_name = "FILE")]
    stats: Option<PathBuf>,
    /// Save the solver state to FILE after every bounce (atomically), so that an
    /// interrupted run can go on with --resume.
    #[arg(long, value_name = "FILE")]
    checkpoint: Option<PathBuf>,
    /// Go on from a checkpoint written by --checkpoint for the same scene, resolution,
    /// directions and --conserve, up to --bounces.
    #[arg(long, value_name = "FILE")]
    resume: Option<PathBuf>,
    /// Refuse a run whose estimated memory is above SIZE: bytes, or a number with K, M, G
    /// or T (powers of 1024), e.g. 512M, 8G [default: 80 % of the physical memory].
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    max_memory: Option<u64>,
    /// Refuse a voxelisation of more than N surface voxels: checked on an estimate before
    /// voxelising, and on the exact count before the solver allocates.
    #[arg(long, value_name = "N")]
    max_voxels: Option<u64>,
    /// Stop once a bounce changes the total flux by less than this fraction of it (e.g.
    /// 1e-3); the bounce count becomes a limit, 1000 unless --bounces is given.
    #[arg(long, value_name = "T", value_parser = parse_tolerance)]
    tolerance: Option<f64>,
    /// Add an estimate of the bounces not computed to the result: the last bounce's
    /// increment continued as a geometric series (ratio measured from the last two).
    #[arg(long)]
    remainder: bool,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct RenderArgs {
    #[command(flatten)]
    common: Common,
    /// Output PNG [default: <scene name>.png in the current directory].
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Also write the linear radiance as OpenEXR (with --false-color: the irradiance).
    #[arg(long, value_name = "FILE")]
    exr: Option<PathBuf>,
    /// Draw each visible voxel's irradiance (W/m², mean of the RGB bands) through the
    /// viridis colour map, with a colour bar at the right edge, instead of the lit scene.
    #[arg(long, alias = "false-colour")]
    false_color: bool,
    /// Irradiance at the top of the false-colour scale, W/m² [default: the 99th
    /// percentile of the visible irradiance].
    #[arg(long, value_name = "W", requires = "false_color")]
    scale_max: Option<f32>,
    /// False-colour scale in log10 over three decades below the maximum, not linear from 0.
    #[arg(long, requires = "false_color")]
    log_scale: bool,
    /// Image width in pixels [default: the camera's; keeps its aspect if only one is given].
    #[arg(long, value_name = "PX")]
    width: Option<u32>,
    /// Image height in pixels [default: the camera's].
    #[arg(long, value_name = "PX")]
    height: Option<u32>,
    /// How the image is drawn: `smooth` traces the scene's triangles and interpolates the
    /// radiosity from the voxels of each surface; `voxels` shows every voxel side as a
    /// flat square [default: smooth, or voxels for scenes with voxel solids].
    #[arg(long, value_enum, value_name = "LOOK")]
    look: Option<LookArg>,
    /// Samples per pixel, 1 to 256, averaged (anti-aliasing; 1 = one ray through each
    /// pixel centre).
    #[arg(
        long,
        value_name = "N",
        default_value_t = voxrad::output::render::DEFAULT_PIXEL_SAMPLES,
        value_parser = clap::value_parser!(u32).range(1..=i64::from(voxrad::base::limits::MAX_PIXEL_SAMPLES))
    )]
    samples: u32,
}

/// `--directions-scheme`: the library's [`Scheme`], spelled for the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum DirectionsScheme {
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
enum LookArg {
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

#[derive(Debug, Args)]
struct SolveArgs {
    #[command(flatten)]
    common: Common,
    /// Output file; its extension picks the format: .ply (point cloud), .vox
    /// (MagicaVoxel, lit palette), .glb or .gltf (voxel faces with vertex colours)
    /// [default: <scene name>.ply in the current directory].
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// Write an ASCII PLY instead of binary little-endian (PLY output only).
    #[arg(long)]
    ascii: bool,
    /// Also write the scene's triangles, subdivided to about a voxel, with the radiosity
    /// baked into each vertex: .ply, .glb or .gltf.
    #[arg(long, value_name = "FILE")]
    baked_mesh: Option<PathBuf>,
    /// Also write per voxel side NumPy arrays into DIR (created if missing):
    /// positions.npy, normals.npy, radiosity.npy, irradiance.npy, voxel_side.npy.
    #[arg(long, value_name = "DIR")]
    npy: Option<PathBuf>,
    /// Also read the radiosity and irradiance at the points of FILE (JSON: a list of
    /// {"name", "point": [x, y, z], "normal": [x, y, z]}) and write them to --probes-out.
    #[arg(long, value_name = "FILE", requires = "probes_out")]
    probes: Option<PathBuf>,
    /// Where --probes writes the values read (JSON).
    #[arg(long, value_name = "FILE", requires = "probes")]
    probes_out: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return clap_exit(&err),
    };
    install_panic_hook();
    #[cfg(unix)]
    stop_on_signals();
    let result = panic::catch_unwind(AssertUnwindSafe(|| run(cli)));
    if STOPPING.load(std::sync::atomic::Ordering::SeqCst) {
        // A signal arrived: what failed since (a write refused, a bench row killed) is
        // its consequence. The handler prints the one line and exits with 128 + signal.
        loop {
            std::thread::park();
        }
    }
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(err)) => {
            eprintln!("error: {}", voxrad::base::one_line(&format!("{err:#}")));
            let input = err
                .downcast_ref::<voxrad::Error>()
                .is_some_and(voxrad::Error::is_input);
            ExitCode::from(if input { 2 } else { 1 })
        }
        // The panic hook has printed the one error line.
        Err(_) => ExitCode::from(1),
    }
}

/// Report a clap error as one `error: ...` line (help and version print as clap formats them).
fn clap_exit(err: &clap::Error) -> ExitCode {
    if !err.use_stderr() {
        // --help, --version: not errors.
        let _ = err.print();
        return ExitCode::SUCCESS;
    }
    if err.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        // Bare `voxrad`: show what it can do, still a usage error.
        let _ = err.print();
        return ExitCode::from(2);
    }
    let text = err.to_string();
    let mut message = String::new();
    for line in text.lines().map(str::trim) {
        if line.starts_with("Usage:") || line.starts_with("For more information") {
            break;
        }
        if line.is_empty() {
            continue;
        }
        if !message.is_empty() {
            message.push_str(if message.ends_with(':') { " " } else { "; " });
        }
        message.push_str(line);
    }
    let message = message.strip_prefix("error: ").unwrap_or(&message);
    eprintln!("error: {message} (see 'voxrad --help')");
    ExitCode::from(u8::try_from(err.exit_code()).unwrap_or(2))
}

/// A panic is a bug, but the user still gets one `error:` line and exit code 1, not a
/// backtrace dump (several worker threads may panic; only the first is reported).
fn install_panic_hook() {
    static REPORTED: AtomicBool = AtomicBool::new(false);
    panic::set_hook(Box::new(|info| {
        if REPORTED.swap(true, Ordering::SeqCst) {
            return;
        }
        let payload = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        let location = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!(
            "error: internal error: {}{location}",
            voxrad::base::one_line(&payload)
        );
    }));
}

/// On SIGINT or SIGTERM, remove the outputs being written (and stop a benchmark's child),
/// then exit with 128 + the signal's number (130 for Ctrl-C). Outputs are written only at
/// the end and atomically, so what is left is either complete or nothing; a checkpoint
/// already saved stays valid.
/// Set by the signal handler before it removes unfinished outputs.
static STOPPING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(unix)]
fn stop_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    // Without the watcher a signal still ends the run, only without the clean-up.
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            STOPPING.store(true, std::sync::atomic::Ordering::SeqCst);
            voxrad::base::files::abandon_writes();
            bench::stop_child();
            let name = if signal == SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            // Start on a clean line if the progress bar is drawn.
            let clear = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
                "\r\x1b[2K"
            } else {
                ""
            };
            eprintln!("{clear}error: stopped by {name}; unfinished outputs removed");
            std::process::exit(128 + signal);
        }
    });
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Scenes => {
            let names = Scene::builtin_names();
            let width = names.iter().map(|(name, _)| name.len()).max().unwrap_or(0);
            for (name, description) in names {
                println!("{name:width$}  {description}");
            }
            Ok(())
        }
        Command::Render(args) => render(&args),
        Command::Solve(args) => solve(&args),
        Command::Bench(args) => bench::run(&args),
        Command::BenchRow(args) => bench::run_row(&args),
    }
}

fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let common = &args.common;
    validate_common(common)?;
    if args.scale_max.is_some_and(|m| !(m.is_finite() && m > 0.0)) {
        return Err(input("--scale-max: must be a positive number of W/m²"));
    }
    positive("--width", args.width)?;
    positive("--height", args.height)?;
    for (flag, value) in [("--width", args.width), ("--height", args.height)] {
        if value.is_some_and(|v| v > voxrad::base::limits::MAX_IMAGE_SIDE) {
            return Err(input(format!(
                "{flag}: must be at most {}",
                voxrad::base::limits::MAX_IMAGE_SIDE
            )));
        }
    }
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&common.scene, "png"));
    let outputs = [
        Some(&output),
        args.exr.as_ref(),
        common.stats.as_ref(),
        common.checkpoint.as_ref(),
    ];
    check_outputs(outputs.into_iter().flatten())?;
    let options = ImageSize {
        width: args.width,
        height: args.height,
    };
    let look_of = |scene: &Scene| {
        args.look
            .map_or_else(|| Look::default_for(scene), Look::from)
    };
    // The image in floats, its 8-bit copy and the encoded PNG (or EXR) buffer; the smooth
    // look adds its BVH (two nodes of 56 bytes a leaf, 80-byte traced triangles).
    let image_bytes = |scene: &Scene| -> anyhow::Result<u64> {
        if args.look == Some(LookArg::Smooth) && Look::default_for(scene) != Look::Smooth {
            return Err(input(format!(
                "--look smooth: {} has voxel solids, which have no triangles to trace; \
                 use --look voxels",
                scene.name
            )));
        }
        let (w, h) = options.size(&scene.camera);
        let image = w as u64 * h as u64 * (12 + 3 + if args.exr.is_some() { 12 } else { 3 });
        let bvh = match look_of(scene) {
            Look::Smooth => scene.triangles.len() as u64 * (80 + 4 + 56),
            Look::Voxels => 0,
        };
        Ok(image + bvh)
    };

    with_threads(common.threads, || {
        let start = Instant::now();
        let solved = solve_scene(common, start, &image_bytes)?;
        let (voxels, solution, camera) = (&solved.voxels, &solved.solution, &solved.scene.camera);
        // All outputs or none: a failing second file must not leave the first.
        voxrad::base::files::write_group(|| {
            let mut scale = None;
            let image = if args.false_color {
                let (irradiance, hit) = voxrad::output::voxel_look::render_irradiance(
                    voxels, solution, camera, &options,
                );
                let fc_options = FalseColourOptions {
                    scale_max: args.scale_max,
                    log: args.log_scale,
                };
                let fc = voxrad::output::falsecolour::false_colour(&irradiance, &hit, &fc_options);
                voxrad::output::image_files::write_png_rgb8(&output, fc.width, fc.height, &fc.rgb)?;
                scale = Some(voxrad::output::stats::FalseColourScale {
                    min: fc.scale_min,
                    max: fc.scale_max,
                    scale: if fc.log { "log" } else { "linear" },
                });
                irradiance
            } else {
                let image = voxrad::output::render::render_image(
                    &solved.scene,
                    voxels,
                    solution,
                    camera,
                    &ImageOptions {
                        size: options,
                        look: look_of(&solved.scene),
                        samples: args.samples,
                    },
                );
                voxrad::output::image_files::write_png(&output, &image, &display(common))?;
                image
            };
            let mut wrote = vec![&output];
            if let Some(exr) = &args.exr {
                voxrad::output::image_files::write_exr(exr, &image)?;
                wrote.push(exr);
            }
            finish(common, &solved, start, &wrote, scale)
        })
    })
}

fn solve(args: &SolveArgs) -> anyhow::Result<()> {
    use voxrad::output::formats::{MeshFormat, VoxelFormat};
    use voxrad::output::gltf::GltfKind;
    use voxrad::output::{baked_mesh, gltf, npy, vox};
    let common = &args.common;
    validate_common(common)?;
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_output(&common.scene, "ply"));
    // Formats and paths are checked before any work: a typo must not cost a solve.
    let format = VoxelFormat::from_path(&output)?;
    if args.ascii && format != VoxelFormat::Ply {
        return Err(input(format!(
            "--ascii: only for PLY output, not {}",
            output.display()
        )));
    }
    if let Some(mesh) = &args.baked_mesh {
        MeshFormat::from_path(mesh)?;
    }
    // The arrays' files, checked like any other output.
    let npy_files: Vec<PathBuf> = match &args.npy {
        Some(dir) => {
            npy::check_npy_dir(dir)?;
            npy::NPY_FILES.iter().map(|f| dir.join(f)).collect()
        }
        None => Vec::new(),
    };
    // Probes are read before the solve: a bad file must not cost one.
    let probes = match &args.probes {
        Some(path) => voxrad::output::probe::read_probes(path)?,
        None => Vec::new(),
    };
    let outputs = [
        Some(&output),
        args.baked_mesh.as_ref(),
        common.stats.as_ref(),
        common.checkpoint.as_ref(),
        args.probes_out.as_ref(),
    ];
    check_outputs(outputs.into_iter().flatten().chain(&npy_files))?;
    // Beyond the solve: the PLY and the arrays are streamed from the solution; a glTF
    // mesh holds about two faces of four 48-byte vertices a voxel, a baked mesh about
    // one welded vertex (and its share of the weld table) per voxel of its surface.
    let extra_bytes = |scene: &Scene| -> anyhow::Result<u64> {
        if args.baked_mesh.is_some() && scene.triangles.is_empty() {
            return Err(input(format!(
                "--baked-mesh: {} has no triangles to bake (only voxel solids)",
                scene.name
            )));
        }
        let per_voxel = match format {
            VoxelFormat::Glb | VoxelFormat::Gltf => 600,
            VoxelFormat::Ply | VoxelFormat::Vox => 0,
        } + if args.baked_mesh.is_some() { 200 } else { 0 };
        if per_voxel == 0 {
            return Ok(0);
        }
        let voxels = voxrad::voxels::estimate::estimate_voxels(scene, scene.settings.resolution)?;
        Ok(voxels.saturating_mul(per_voxel))
    };

    with_threads(common.threads, || {
        let start = Instant::now();
        let solved = solve_scene(common, start, &extra_bytes)?;
        let (voxels, solution) = (&solved.voxels, &solved.solution);
        // All outputs or none: a failing third file must not leave the first two.
        voxrad::base::files::write_group(|| {
            let display = display(common);
            match format {
                VoxelFormat::Ply => {
                    voxrad::output::ply::write_ply(&output, voxels, solution, args.ascii, &display)?
                }
                VoxelFormat::Vox => vox::write_vox(&output, voxels, solution, &display)?,
                VoxelFormat::Glb => {
                    gltf::write_gltf(&output, voxels, solution, GltfKind::Glb, &display)?
                }
                VoxelFormat::Gltf => {
                    gltf::write_gltf(&output, voxels, solution, GltfKind::Json, &display)?
                }
            }
            let mut wrote = vec![&output];
            if let Some(path) = &args.baked_mesh {
                let mesh = baked_mesh::bake_mesh(&solved.scene, voxels, solution, 1.0);
                if mesh.unmatched > 0 && !common.quiet {
                    eprintln!(
                        "warning: {path}: {} of {} vertices found no voxel of their surface and are black",
                        mesh.unmatched,
                        mesh.positions.len(),
                        path = path.display()
                    );
                }
                baked_mesh::write_baked_mesh(path, &mesh, &display)?;
                wrote.push(path);
            }
            if let Some(dir) = &args.npy {
                npy::write_npy(dir, voxels, solution)?;
                wrote.push(dir);
            }
            if let Some(path) = &args.probes_out {
                let values =
                    voxrad::output::probe::probe_values(&solved.scene, voxels, solution, &probes);
                let missed = values.iter().filter(|v| v.is_none()).count();
                if missed > 0 && !common.quiet {
                    eprintln!(
                        "warning: {}: {missed} of {} probes found no surface facing their normal within a voxel (null)",
                        path.display(),
                        probes.len()
                    );
                }
                voxrad::output::probe::write_probe_values(path, &probes, &values)?;
                wrote.push(path);
            }
            finish(common, &solved, start, &wrote, None)
        })
    })
}

/// How display colours are made from `--exposure` and `--tone-map`.
fn display(common: &Common) -> Display {
    Display::new(common.exposure, common.tone_map)
}

/// A loaded, voxelised and solved scene, with what it took.
struct Solved {
    scene: Scene,
    voxels: VoxelScene,
    solution: Solution,
    resolution: u32,
    seconds: Seconds,
    /// The memory the run was estimated to need.
    estimated_bytes: u64,
    /// The bounce a `--resume` went on from.
    resumed_at: Option<u32>,
}

/// The common pipeline: load, apply the command-line overrides, check the memory needed,
/// voxelise, check it again exactly, solve (from a checkpoint if asked). `extra_bytes` is
/// what the command needs beyond the solve (an image).
fn solve_scene(
    common: &Common,
    start: Instant,
    extra_bytes: &dyn Fn(&Scene) -> anyhow::Result<u64>,
) -> anyhow::Result<Solved> {
    let mut scene = Scene::load(&common.scene)?;
    if !common.quiet {
        for warning in &scene.warnings {
            eprintln!("warning: {warning}");
        }
    }
    let settings = &mut scene.settings;
    settings.resolution = common.resolution.unwrap_or(settings.resolution);
    settings.directions = common.directions.unwrap_or(settings.directions);
    settings.bounces = match (common.bounces, common.tolerance) {
        (Some(k), _) => k,
        // The tolerance decides when to stop; the bounce count is only a safety net.
        (None, Some(_)) => TOLERANCE_BOUNCES,
        (None, None) => settings.bounces,
    };
    settings.conserve |= common.conserve;
    // The same limits as in a scene file, so a flag cannot ask for more than a file can.
    settings.check().map_err(|e| input(format!("--{e}")))?;
    let settings = scene.settings;

    // Before voxelising: the voxeliser's and the solver's allocations follow the count.
    let limit = memory_limit(common.max_memory);
    let threads = rayon::current_num_threads();
    let guess = voxrad::voxels::estimate::estimate_voxels(&scene, settings.resolution)?;
    // The voxeliser's own grid: a solid's lattice when the scene has solids.
    let grid = voxrad::voxels::grid::scene_grid(&scene, settings.resolution)?;
    let extra = extra_bytes(&scene)?;
    let needed = |voxels: u64, dims| {
        voxrad::transport::memory::estimated_solve_bytes(voxels, dims, settings.directions, threads)
            .saturating_add(extra)
            .saturating_add(
                (scene.triangles.len() as u64)
                    .saturating_mul(voxrad::transport::direct_light::BYTES_PER_TRIANGLE),
            )
    };
    let what = |voxels: String| {
        format!(
            "{voxels}, at least {} directions, {threads} threads",
            settings.directions
        )
    };
    let too_many = |voxels: u64, how: &str| match common.max_voxels {
        Some(max) if voxels > max => Err(input(format!(
            "{}: {how} {voxels} voxels at resolution {}, more than --max-voxels {max} \
             (lower --resolution)",
            scene.name, settings.resolution
        ))),
        _ => Ok(()),
    };
    too_many(guess, "about")?;
    check_memory(
        &scene.name,
        needed(guess, grid.dims),
        &what(format!("about {guess} voxels expected")),
        limit,
    )?;

    let t = Instant::now();
    let voxels = voxrad::voxels::voxelize::voxelize(&scene, settings.resolution)?;
    let voxelize = t.elapsed().as_secs_f64();
    let count = voxels.voxels().len() as u64;
    too_many(count, "voxelised to")?;
    let estimated_bytes = needed(count, voxels.grid().dims);
    check_memory(
        &scene.name,
        estimated_bytes,
        &what(format!("{count} voxels")),
        limit,
    )?;

    let t = Instant::now();
    let options = SolveOptions {
        directions: settings.directions,
        bounces: settings.bounces,
        conserve: settings.conserve,
        tolerance: common.tolerance,
        remainder: common.remainder,
        scheme: common.directions_scheme.into(),
        shadow_rays: common.shadow_rays,
    };
    let fingerprint = (common.checkpoint.is_some() || common.resume.is_some())
        .then(|| voxrad::transport::checkpoint::fingerprint(&voxels, &options));
    let resume = match (&common.resume, &fingerprint) {
        (Some(path), Some(fp)) => Some(voxrad::transport::checkpoint::read(path, fp, &options)?),
        _ => None,
    };
    let resumed_at = resume.as_ref().map(|s| s.bounces);
    let mut save = |state: &SolverState| match (&common.checkpoint, &fingerprint) {
        (Some(path), Some(fp)) => voxrad::transport::checkpoint::write(path, fp, state),
        _ => Ok(()),
    };
    let hooks = SolveHooks {
        resume,
        on_state: Some(&mut save),
        ..SolveHooks::default()
    };
    let bar = (!common.quiet).then(|| Bar::new("solving", start));
    let progress: &dyn Progress = match &bar {
        Some(bar) => bar,
        None => &NoProgress,
    };
    let solution = voxrad::transport::solve::solve_with(&voxels, &options, progress, hooks);
    if let Some(bar) = &bar {
        bar.finish();
    }
    let solution = solution?;
    let solve = t.elapsed().as_secs_f64();
    if common.remainder && solution.remainder().is_none() && !common.quiet {
        eprintln!(
            "warning: --remainder: the decay is measured from the last two bounces of this \
             run, which computed {}; nothing was added",
            solution.bounces() - resumed_at.unwrap_or(0)
        );
    }

    Ok(Solved {
        scene,
        voxels,
        solution,
        resolution: settings.resolution,
        seconds: Seconds {
            voxelize,
            solve,
            total: 0.0,
        },
        estimated_bytes,
        resumed_at,
    })
}

/// A memory limit and where it comes from, for the message.
#[derive(Clone, Copy)]
struct Limit {
    bytes: u64,
    /// The physical memory it is 80 % of, when not given by --max-memory.
    physical: Option<u64>,
}

/// `--max-memory`, else 80 % of the physical memory; none where that is unknown (not
/// Linux): refusing a run on a guessed size would be worse than not checking.
fn memory_limit(flag: Option<u64>) -> Option<Limit> {
    if let Some(bytes) = flag {
        return Some(Limit {
            bytes,
            physical: None,
        });
    }
    let total = voxrad::base::memory::physical_memory()?;
    Some(Limit {
        bytes: total / 5 * 4,
        physical: Some(total),
    })
}

/// Refuse (an input error: the user asked for too much) a run needing more than `limit`.
fn check_memory(name: &str, needed: u64, what: &str, limit: Option<Limit>) -> anyhow::Result<()> {
    let Some(limit) = limit.filter(|l| needed > l.bytes) else {
        return Ok(());
    };
    let of = match limit.physical {
        Some(total) => format!("80 % of the {} of physical memory", format_bytes(total)),
        None => "--max-memory".into(),
    };
    // Rounded up, so the suggested value is enough.
    let suggest = if needed > 16 << 30 {
        format!("{}G", needed.div_ceil(1 << 30))
    } else {
        format!("{}M", needed.div_ceil(1 << 20))
    };
    Err(input(format!(
        "{name}: needs about {} of memory ({what}), more than the limit of {} ({of}); \
         lower --resolution, --directions or --threads, or raise the limit with --max-memory {suggest}",
        format_bytes(needed),
        format_bytes(limit.bytes),
    )))
}

/// `1.5 GiB`, `12.0 MiB`, `512 B`.
fn format_bytes(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let mut value = bytes as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

/// Parse `--max-memory`: bytes, or a number (decimals allowed) with K, M, G or T, each a
/// power of 1024, optionally followed by `B` or `iB` (`512M`, `8G`, `1.5GiB`, `4096`).
fn parse_size(text: &str) -> Result<u64, String> {
    let bad = || {
        format!(
            "cannot read {text:?} as a size: give bytes, or a number with K, M, G or T (e.g. 512M, 8G)"
        )
    };
    let t = text.trim();
    let lower = t.to_ascii_lowercase();
    let t = lower
        .strip_suffix("ib")
        .or_else(|| lower.strip_suffix('b'))
        .unwrap_or(&lower);
    let (number, shift) = match t.chars().last() {
        Some('k') => (&t[..t.len() - 1], 10),
        Some('m') => (&t[..t.len() - 1], 20),
        Some('g') => (&t[..t.len() - 1], 30),
        Some('t') => (&t[..t.len() - 1], 40),
        _ => (t, 0),
    };
    let number = number.trim();
    if number.is_empty() || !number.chars().all(|c| c.is_ascii_digit() || c == '.') {
        return Err(bad());
    }
    let value: f64 = number.parse().map_err(|_| bad())?;
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!(
            "{text:?}: must be at least 1 byte and below 16 EiB"
        ));
    }
    Ok(bytes as u64)
}

/// Write the stats file if asked for, and print the summary line unless quiet.
fn finish(
    common: &Common,
    solved: &Solved,
    start: Instant,
    wrote: &[&PathBuf],
    false_colour: Option<voxrad::output::stats::FalseColourScale>,
) -> anyhow::Result<()> {
    let seconds = Seconds {
        total: start.elapsed().as_secs_f64(),
        ..solved.seconds
    };
    if let Some(path) = &common.stats {
        let stats = Stats {
            voxels: solved.voxels.voxels().len(),
            directions: solved.solution.directions(),
            shadow_rays: solved.solution.shadow_rays(),
            bounces: solved.solution.bounces(),
            resolution: solved.resolution,
            voxel_size: solved.voxels.grid().voxel_size,
            seconds,
            peak_rss_bytes: voxrad::base::memory::peak_rss_bytes(),
            estimated_bytes: solved.estimated_bytes,
            bounce_flux: solved.solution.bounce_flux().to_vec(),
            bounce_residual: solved.solution.bounce_residuals(),
            remainder: solved.solution.remainder(),
            power: Some(solved.solution.power_balance(&solved.voxels)),
            false_colour,
        };
        voxrad::output::stats::write_stats(path, &stats)?;
    }
    if !common.quiet {
        let files = wrote
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let resumed = solved
            .resumed_at
            .map(|k| format!(" (resumed at bounce {k})"))
            .unwrap_or_default();
        // The scale a false-colour image used, so its colours can be read as values.
        let scale = false_colour
            .map(|s| format!("; false colour {} {} to {} W/m²", s.scale, s.min, s.max))
            .unwrap_or_default();
        eprintln!(
            "{}: {} voxels, {} directions, {} bounces{resumed}; voxelize {:.2} s, solve {:.2} s, total {:.2} s{scale}; wrote {files}",
            solved.scene.name,
            solved.voxels.voxels().len(),
            solved.solution.directions(),
            solved.solution.bounces(),
            seconds.voxelize,
            seconds.solve,
            seconds.total,
        );
    }
    Ok(())
}

/// Run `work` on a rayon pool of `threads` threads (all cores when `None`), so the
/// library's parallel loops honour `--threads`.
pub(crate) fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> anyhow::Result<T> + Send,
) -> anyhow::Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    pool.install(work)
}

fn validate_common(common: &Common) -> anyhow::Result<()> {
    positive("--resolution", common.resolution)?;
    positive("--directions", common.directions)?;
    positive("--threads", common.threads)?;
    if !common.exposure.is_finite() {
        return Err(input("--exposure: must be a finite number"));
    }
    // Fail at once rather than after voxelising; the file's contents are checked later.
    if let Some(path) = &common.resume {
        if !path.is_file() {
            return Err(input(format!(
                "--resume: {}: no such checkpoint file",
                path.display()
            )));
        }
    }
    Ok(())
}

/// Reject an explicit 0 for a count that must be at least 1.
fn positive<T: Default + PartialEq>(flag: &str, value: Option<T>) -> anyhow::Result<()> {
    if value.is_some_and(|v| v == T::default()) {
        return Err(input(format!("{flag}: must be at least 1")));
    }
    Ok(())
}

/// The bounce limit with `--tolerance` and no `--bounces`.
const TOLERANCE_BOUNCES: u32 = 1000;

fn parse_tolerance(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 && t < 1.0 => Ok(t),
        _ => Err(format!("must be a number in (0, 1), got {s:?}")),
    }
}

/// Fail before any work when an output cannot be created (missing directory): a long
/// solve should not end in an error the user could have been told about at once.
/// Fail before any work when an output cannot be written, or when two outputs name one
/// file (one would silently replace the other).
fn check_outputs<'a>(paths: impl IntoIterator<Item = &'a PathBuf>) -> anyhow::Result<()> {
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    for path in paths {
        // A folder the run will create (--npy) is probed at its parent.
        let probe = if path
            .parent()
            .is_some_and(|d| !d.as_os_str().is_empty() && !d.exists())
        {
            path.parent().unwrap()
        } else {
            path.as_path()
        };
        voxrad::base::files::check_writable(probe)?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let same = std::fs::canonicalize(dir)
            .unwrap_or_else(|_| dir.to_path_buf())
            .join(path.file_name().unwrap_or_default());
        if let Some((_, first)) = seen.iter().find(|(p, _)| *p == same) {
            return Err(input(format!(
                "{} and {}: two outputs name the same file",
                first.display(),
                path.display()
            )));
        }
        seen.push((same, path));
    }
    Ok(())
}

/// `<scene stem>.<ext>` in the current directory: `cornell` gives `cornell.png`,
/// `rooms/hall.toml` gives `hall.png`.
fn default_output(scene: &str, ext: &str) -> PathBuf {
    let stem = Path::new(scene)
        .file_stem()
        .map_or("out".into(), |s| s.to_string_lossy());
    PathBuf::from(format!("{stem}.{ext}"))
}

pub(crate) fn input(message: impl Into<String>) -> anyhow::Error {
    voxrad::Error::input(message).into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }

    #[test]
    fn default_outputs() {
        assert_eq!(
            default_output("cornell", "png"),
            PathBuf::from("cornell.png")
        );
        assert_eq!(
            default_output("rooms/hall.toml", "ply"),
            PathBuf::from("hall.ply")
        );
    }

    #[test]
    fn sizes() {
        assert_eq!(parse_size("4096"), Ok(4096));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("8G"), Ok(8 << 30));
        assert_eq!(parse_size("8g"), Ok(8 << 30));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("64kB"), Ok(64 << 10));
        assert_eq!(parse_size("2T"), Ok(2 << 40));
        for bad in [
            "",
            "M",
            "abc",
            "-1G",
            "1e3",
            "0",
            "0.5",
            "12Q",
            "1..5G",
            "99999999999T",
        ] {
            assert!(parse_size(bad).is_err(), "{bad:?} accepted");
        }
        assert_eq!(format_bytes(512), "512 B");
        assert_eq!(format_bytes(3 << 29), "1.5 GiB");
    }

    #[test]
    fn memory_refusal_says_what_and_how() {
        let limit = Limit {
            bytes: 1 << 20,
            physical: None,
        };
        assert!(check_memory("s", 1 << 20, "x", Some(limit)).is_ok());
        assert!(check_memory("s", u64::MAX, "x", None).is_ok());
        let err = check_memory("s", 3 << 20, "10 voxels", Some(limit)).unwrap_err();
        let text = err.to_string();
        for part in ["3.0 MiB", "10 voxels", "1.0 MiB", "--max-memory 3M"] {
            assert!(text.contains(part), "{part:?} not in {text}");
        }
        assert!(
            err.downcast_ref::<voxrad::Error>()
                .is_some_and(voxrad::Error::is_input)
        );
    }

    #[test]
    fn zero_counts_are_input_errors() {
        let err = positive("--resolution", Some(0u32)).unwrap_err();
        assert_eq!(err.to_string(), "--resolution: must be at least 1");
        assert!(
            err.downcast_ref::<voxrad::Error>()
                .is_some_and(voxrad::Error::is_input)
        );
        assert!(positive("--resolution", Some(1u32)).is_ok());
        assert!(positive::<u32>("--resolution", None).is_ok());
    }
}
