//! `voxrad bench`: a fixed suite of solves of the built-in Cornell box, reported as a
//! table (or JSON) of speed and memory.
//!
//! Every row runs in a child process (this binary's hidden `bench-row` command), so that
//! its peak memory is its own (the kernel's high-water mark only grows) and its thread
//! pool has exactly the row's threads. The suites and columns are documented in
//! docs/cli.md.

use std::io::{Read, Write};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

use anyhow::{Context as _, bail};
use clap::Args;
use serde_json::{Value, json};
use voxrad::scene::Scene;
use voxrad::transport::options::SolveOptions;
use voxrad::transport::progress::NoProgress;

/// The seed paper's run (2005): 2e6 voxels, 15 000 directions, 6 bounces in 27 hours.
const SEED_VOXELS: f64 = 2e6;
const SEED_DIRECTIONS: f64 = 15_000.0;
const SEED_BOUNCES: f64 = 6.0;
const SEED_SECONDS: f64 = 97_200.0;

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Tiny rows that finish in a second or two (for tests: the numbers mean little).
    #[arg(long, conflicts_with = "seed_workload")]
    quick: bool,
    /// Run the seed paper's whole workload instead: about 2e6 voxels, 15 000 directions,
    /// 6 bounces, on all cores (26 minutes on this project's 2 cores).
    #[arg(long)]
    seed_workload: bool,
    /// Print JSON on stdout instead of the table.
    #[arg(long)]
    json: bool,
}

/// One row of the suite, as run by the child.
#[derive(Debug, Args, Clone)]
pub struct RowArgs {
    #[arg(long, default_value = "cornell")]
    scene: String,
    #[arg(long)]
    resolution: u32,
    #[arg(long)]
    directions: u32,
    #[arg(long)]
    bounces: u32,
    #[arg(long)]
    threads: usize,
    /// Time the brute-force reference solver instead of the fast one.
    #[arg(long)]
    reference: bool,
}

/// A row: (resolution, directions, bounces, threads) of the built-in cornell box.
type Spec = (u32, u32, u32, usize);

/// The default suite. Resolutions 128, 290 and 555 give about 1.1e5, 5.6e5 and 2.0e6
/// voxels; big rows do one bounce (the cost per bounce is what matters) so that the
/// whole suite takes about a minute on this 2-core machine (15 ns a visit on the
/// small scene, about twice that on the big ones, where the voxel data leave the cache).
const DEFAULT_SUITE: [Spec; 7] = [
    (128, 1000, 2, 1),
    (128, 1000, 2, 2),
    (128, 4000, 1, 2),
    (128, 15_000, 1, 2),
    (290, 2000, 1, 1),
    (290, 2000, 1, 2),
    (555, 1000, 1, 2),
];

const QUICK_SUITE: [Spec; 2] = [(16, 100, 1, 1), (16, 100, 1, 2)];

/// The reference solver walks every line voxel by voxel: a small scene only.
const REFERENCE: Spec = (64, 200, 1, 1);
const QUICK_REFERENCE: Spec = (12, 50, 1, 1);

/// The child process of the row being run, so a signal handler can stop it.
static CHILD: Mutex<Option<Child>> = Mutex::new(None);

/// Kill the running row's child process, if any (on SIGINT or SIGTERM).
#[cfg_attr(not(unix), allow(dead_code))]
pub fn stop_child() {
    let mut child = CHILD.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some(child) = child.as_mut() {
        let _ = child.kill();
    }
}

/// The child side: solve one row and print its measurements as one JSON object.
pub fn run_row(args: &RowArgs) -> anyhow::Result<()> {
    let scene = Scene::load(&args.scene)?;
    let options = SolveOptions::new(args.directions, args.bounces);
    let (voxels, voxelize, solution, solve) =
        crate::commands::with_threads(Some(args.threads), || {
            let t = Instant::now();
            let voxels = voxrad::voxels::voxelize::voxelize(&scene, args.resolution)?;
            let voxelize = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let solution = if args.reference {
                voxrad::transport::reference::solve_reference(&voxels, &options)?
            } else {
                voxrad::transport::solve::solve(&voxels, &options, &NoProgress)?
            };
            Ok((voxels, voxelize, solution, t.elapsed().as_secs_f64()))
        })?;
    let row = json!({
        "voxels": voxels.voxels().len(),
        "directions": solution.directions(),
        "bounces": solution.bounces(),
        "threads": args.threads,
        "voxelize_seconds": voxelize,
        "solve_seconds": solve,
        "peak_rss_bytes": voxrad::base::memory::peak_rss_bytes(),
    });
    println!("{row}");
    Ok(())
}

/// Run `spec` in a child process and return its measurements.
fn measure(spec: Spec, reference: bool) -> anyhow::Result<Value> {
    let (resolution, directions, bounces, threads) = spec;
    let exe = std::env::current_exe().context("bench: cannot find the voxrad binary")?;
    let mut command = Command::new(exe);
    command.arg("bench-row").args([
        "--resolution",
        &resolution.to_string(),
        "--directions",
        &directions.to_string(),
        "--bounces",
        &bounces.to_string(),
        "--threads",
        &threads.to_string(),
    ]);
    if reference {
        command.arg("--reference");
    }
    // Held from the spawn until the child is stored, so a signal in between cannot miss
    // it (the handler's `stop_child` waits for the lock).
    let mut slot = CHILD.lock().unwrap_or_else(PoisonError::into_inner);
    let mut child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .context("bench: cannot start a row's process")?;
    let (mut stdout, mut stderr) = (child.stdout.take(), child.stderr.take());
    *slot = Some(child);
    drop(slot);
    // The row prints one short line on stdout and at most an error line on stderr, so
    // reading one pipe after the other cannot fill the other and block.
    let (mut out, mut err) = (String::new(), String::new());
    let pipes: [(Option<&mut dyn Read>, &mut String); 2] = [
        (stdout.as_mut().map(|p| p as &mut dyn Read), &mut out),
        (stderr.as_mut().map(|p| p as &mut dyn Read), &mut err),
    ];
    let read = pipes.into_iter().try_for_each(|(pipe, text)| match pipe {
        Some(pipe) => pipe.read_to_string(text).map(drop),
        None => Ok(()),
    });
    let child = CHILD.lock().unwrap_or_else(PoisonError::into_inner).take();
    let Some(mut child) = child else {
        bail!("bench: row process lost");
    };
    if read.is_err() {
        let _ = child.kill();
    }
    let status = child.wait().context("bench: waiting for a row")?;
    read.context("bench: reading a row's output")?;
    let row = format!("cornell at resolution {resolution}, {directions} directions");
    if !status.success() {
        let why = err.lines().last().unwrap_or("no message").trim();
        let why = why.strip_prefix("error: ").unwrap_or(why);
        bail!("bench: the row {row} failed ({status}): {why}");
    }
    serde_json::from_str(out.trim())
        .with_context(|| format!("bench: the row {row} printed {out:?}"))
}

/// Visits per second per core of a measured row.
fn rate_per_core(row: &Value) -> f64 {
    visits(row) / seconds(row) / row["threads"].as_f64().unwrap_or(1.0)
}

/// A visit is one voxel met on one line partition, as the seed counts them: a partition
/// serves a direction pair `{sigma, -sigma}`, so a solve makes
/// `bounces x directions / 2 x voxels` visits (the seed's workload: 9e10).
fn visits(row: &Value) -> f64 {
    ["bounces", "directions", "voxels"]
        .iter()
        .map(|k| row[k].as_f64().unwrap_or(0.0))
        .product::<f64>()
        / 2.0
}

/// Solve seconds, kept away from zero so that rates stay finite on tiny rows.
fn seconds(row: &Value) -> f64 {
    row["solve_seconds"].as_f64().unwrap_or(0.0).max(1e-9)
}

/// The columns of one row, from its measurements.
fn row_columns(spec: Spec, m: &Value, reference_rate: f64) -> Value {
    let seed_rate = SEED_VOXELS * SEED_DIRECTIONS / 2.0 * SEED_BOUNCES / SEED_SECONDS;
    let voxels = m["voxels"].as_u64().unwrap_or(0);
    let peak = m["peak_rss_bytes"].as_u64().unwrap_or(0);
    json!({
        "scene": "cornell",
        "resolution": spec.0,
        "voxels": voxels,
        "directions": m["directions"],
        "bounces": m["bounces"],
        "threads": m["threads"],
        "solve_seconds": m["solve_seconds"],
        "visits": visits(m) as u64,
        "visits_per_second_per_core": rate_per_core(m),
        "peak_rss_bytes": peak,
        "bytes_per_voxel": peak as f64 / voxels.max(1) as f64,
        "vs_reference": rate_per_core(m) / reference_rate,
        "vs_seed": visits(m) / seconds(m) / seed_rate,
    })
}

const HEADER: [&str; 11] = [
    "scene",
    "voxels",
    "directions",
    "bounces",
    "threads",
    "solve s",
    "visits/s/core",
    "peak RSS",
    "B/voxel",
    "vs reference",
    "vs seed",
];
const WIDTHS: [usize; 11] = [7, 9, 10, 7, 7, 8, 13, 10, 7, 12, 8];

fn table_line(cells: &[String]) -> String {
    let mut line = String::new();
    for (i, (cell, width)) in cells.iter().zip(WIDTHS).enumerate() {
        if i == 0 {
            line.push_str(&format!("{cell:<width$}"));
        } else {
            line.push_str(&format!("  {cell:>width$}"));
        }
    }
    line
}

fn table_row(r: &Value) -> String {
    let f = |k: &str| r[k].as_f64().unwrap_or(0.0);
    table_line(&[
        r["scene"].as_str().unwrap_or("").to_string(),
        r["voxels"].to_string(),
        r["directions"].to_string(),
        r["bounces"].to_string(),
        r["threads"].to_string(),
        format!("{:.2}", f("solve_seconds")),
        format!("{:.2e}", f("visits_per_second_per_core")),
        format!("{:.1} MB", f("peak_rss_bytes") / 1e6),
        format!("{:.0}", f("bytes_per_voxel")),
        format!("{:.0}x", f("vs_reference")),
        format!("{:.1}x", f("vs_seed")),
    ])
}

/// The parent side: run the suite, printing the table row by row (or JSON at the end).
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let start = Instant::now();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (suite, name, reference): (Vec<Spec>, &str, Spec) = if args.quick {
        (QUICK_SUITE.to_vec(), "quick", QUICK_REFERENCE)
    } else if args.seed_workload {
        (vec![(555, 15_000, 6, cores)], "seed-workload", REFERENCE)
    } else {
        (DEFAULT_SUITE.to_vec(), "default", REFERENCE)
    };
    let mut stdout = std::io::stdout();

    // The reference first, and the fast solver on the same small scene for a like-for-like
    // speed-up; every row's `vs_reference` compares its rate per visit with the reference's.
    let slow = measure(reference, true)?;
    let fast = measure(reference, false)?;
    let reference_rate = rate_per_core(&slow);
    let reference_json = json!({
        "scene": "cornell",
        "resolution": reference.0,
        "voxels": slow["voxels"],
        "directions": slow["directions"],
        "bounces": slow["bounces"],
        "threads": slow["threads"],
        "solve_seconds": slow["solve_seconds"],
        "visits_per_second_per_core": reference_rate,
        "fast_solve_seconds": fast["solve_seconds"],
        "fast_speedup": seconds(&slow) / seconds(&fast),
    });
    if !args.json {
        writeln!(
            stdout,
            "voxrad bench ({name} suite): built-in cornell box, one child process per row"
        )?;
        writeln!(stdout, "{}", table_line(&HEADER.map(String::from)))?;
        stdout.flush()?;
    }
    let mut rows = Vec::new();
    for spec in suite {
        let row = row_columns(spec, &measure(spec, false)?, reference_rate);
        if !args.json {
            writeln!(stdout, "{}", table_row(&row))?;
            stdout.flush()?;
        }
        rows.push(row);
    }
    let seed_rate = SEED_VOXELS * SEED_DIRECTIONS / 2.0 * SEED_BOUNCES / SEED_SECONDS;
    let total = start.elapsed().as_secs_f64();
    if args.json {
        let report = json!({
            "suite": name,
            "rows": rows,
            "reference": reference_json,
            "seed": {
                "voxels": SEED_VOXELS,
                "directions": SEED_DIRECTIONS,
                "bounces": SEED_BOUNCES,
                "seconds": SEED_SECONDS,
                "visits_per_second": seed_rate,
            },
            "total_seconds": total,
        });
        writeln!(stdout, "{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        writeln!(
            stdout,
            "reference: brute-force solver on cornell at resolution {} ({} voxels, {} directions, \
             1 bounce, 1 thread): {:.2} s, {:.2e} visits/s/core; the fast solver takes {:.3} s \
             there ({:.0}x)",
            reference.0,
            slow["voxels"],
            slow["directions"],
            seconds(&slow),
            reference_rate,
            seconds(&fast),
            seconds(&slow) / seconds(&fast),
        )?;
        writeln!(
            stdout,
            "seed (2005): 2e6 voxels, 15 000 directions, 6 bounces in 97 200 s: {seed_rate:.2e} visits/s"
        )?;
        writeln!(stdout, "total {total:.1} s")?;
    }
    Ok(())
}
