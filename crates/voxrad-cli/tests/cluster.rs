//! Cluster mode under `mpirun` (`--features mpi`): 1, 2 and 3 ranks give the plain
//! solution to float rounding, the same bits run after run; bad input and ranks of
//! different scenes stop every rank with one error line; checkpoints resume across rank
//! counts; SIGTERM and a killed rank end the job at once. Without the feature these
//! tests say they are skipped.

/// Stands for the cluster tests in a build without the feature, so that cargo's report
/// says they were skipped and why.
#[cfg(not(feature = "mpi"))]
#[test]
#[ignore = "skipped: the cluster tests need --features mpi (and OpenMPI's mpirun)"]
fn cluster_tests_need_the_mpi_feature() {}

#[cfg(feature = "mpi")]
mod common;

#[cfg(feature = "mpi")]
mod mpi_runs {
    use std::path::Path;
    use std::process::{Child, Command, Output, Stdio};
    use std::time::{Duration, Instant};

    use super::common::{assert_ok, stderr, voxrad};

    /// No test may hang: a job past this is killed and fails its test.
    const LIMIT: Duration = Duration::from_secs(120);

    fn mpirun_command(dir: &Path, ranks: &[(usize, &[&str])]) -> Command {
        let mut cmd = Command::new("mpirun");
        // -q: mpirun's own notices (a rank's non-zero exit) off, so the tests see voxrad's.
        cmd.current_dir(dir)
            .args(["-q", "--oversubscribe", "--allow-run-as-root"])
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            // Containers often forbid the cross-memory attach of the shared-memory transport.
            .env("OMPI_MCA_btl_vader_single_copy_mechanism", "none");
        for (i, (np, args)) in ranks.iter().enumerate() {
            if i > 0 {
                cmd.arg(":");
            }
            cmd.arg("-np")
                .arg(np.to_string())
                .arg(env!("CARGO_BIN_EXE_voxrad"))
                .args(*args);
        }
        cmd
    }

    fn wait(mut child: Child) -> Output {
        let start = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if start.elapsed() > LIMIT {
                let _ = child.kill();
                panic!("mpirun ran past {LIMIT:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        child.wait_with_output().unwrap()
    }

    fn spawn(dir: &Path, ranks: &[(usize, &[&str])]) -> Child {
        mpirun_command(dir, ranks)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("mpirun not found: the mpi feature's tests need OpenMPI's mpirun")
    }

    /// `mpirun -np N voxrad args...`, one rank thread each (the machine's cores shared).
    fn mpirun(dir: &Path, np: usize, args: &[&str]) -> Output {
        let mut args = args.to_vec();
        args.extend(["--threads", "1"]);
        wait(spawn(dir, &[(np, &args)]))
    }

    /// The float32 rows of a .npy file written by --npy.
    fn npy(path: &Path) -> Vec<f32> {
        let bytes = std::fs::read(path).unwrap();
        let header = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        bytes[10 + header..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    /// Equal to float rounding: within 1e-5 of the largest value.
    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: lengths");
        let scale = a.iter().fold(0f32, |m, x| m.max(x.abs())).max(1e-12);
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 1e-5 * scale,
                "{what}[{i}]: {x} vs {y} (scale {scale})"
            );
        }
    }

    fn arrays(dir: &Path) -> [Vec<f32>; 2] {
        ["radiosity.npy", "irradiance.npy"].map(|f| npy(&dir.join(f)))
    }

    /// voxrad's one error line. OpenMPI's own diagnostics (`[host:pid] ...`, which `-q`
    /// does not always silence under load) are not voxrad's and are left out.
    fn one_error_line(out: &Output) -> String {
        let err = stderr(out);
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('['))
            .collect();
        assert_eq!(lines.len(), 1, "one error line expected:\n{err}");
        assert!(lines[0].starts_with("error: "), "{err}");
        lines[0].to_string()
    }

    /// 1, 2 and 3 ranks against one process, for `scene` solved with `flags`.
    fn ranks_match_one_process(scene: &str, flags: &[&str]) {
        let dir = tempfile::tempdir().unwrap();
        let mut args = vec!["solve", scene, "-q"];
        args.extend(flags);
        let plain = dir.path().join("plain");
        let mut one = args.clone();
        one.extend(["-o", "plain.ply", "--npy", "plain"]);
        assert_ok(&voxrad(dir.path(), &one));
        let [radiosity, irradiance] = arrays(&plain);
        let mut first_three = None;
        for np in [1, 2, 3, 3] {
            let name = format!("np{np}");
            let mut many = args.clone();
            let ply = format!("{name}.ply");
            let stats = format!("{name}.json");
            many.extend(["-o", &ply, "--npy", &name, "--stats", &stats]);
            let out = mpirun(dir.path(), np, &many);
            assert_ok(&out);
            assert!(stderr(&out).is_empty(), "quiet: {}", stderr(&out));
            // Rank 0's stats hold every rank's timings.
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(dir.path().join(&stats)).unwrap()).unwrap();
            assert_eq!(json["cluster"]["ranks"], np);
            let per_rank = json["cluster"]["per_rank"].as_array().unwrap();
            assert_eq!(per_rank.len(), np);
            assert!(
                per_rank
                    .iter()
                    .all(|r| r["compute"].as_f64().unwrap() > 0.0)
            );
            let [r, i] = arrays(&dir.path().join(&name));
            close(&r, &radiosity, &format!("{scene} np {np} radiosity"));
            close(&i, &irradiance, &format!("{scene} np {np} irradiance"));
            if np == 3 {
                // The same rank count gives the same bits, run after run.
                let bytes = std::fs::read(dir.path().join(&ply)).unwrap();
                match &first_three {
                    None => first_three = Some(bytes),
                    Some(first) => assert!(*first == bytes, "np 3 differs between runs"),
                }
            }
        }
    }

    #[test]
    fn cornell_on_1_2_and_3_ranks_is_the_one_process_solution() {
        ranks_match_one_process(
            "cornell",
            &[
                "--resolution",
                "24",
                "--directions",
                "300",
                "--bounces",
                "3",
            ],
        );
    }

    #[test]
    fn sky_sun_and_light_groups_on_1_2_and_3_ranks() {
        let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/lamps.toml");
        ranks_match_one_process(
            scene,
            &[
                "--resolution",
                "20",
                "--directions",
                "200",
                "--bounces",
                "2",
                "--light-groups",
                "--conserve",
            ],
        );
    }

    /// Each sphere's pairs shared among the ranks, the switch at bounce 3 in step.
    #[test]
    fn later_directions_on_1_2_and_3_ranks() {
        let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/lamps.toml");
        ranks_match_one_process(
            scene,
            &[
                "--resolution",
                "20",
                "--directions",
                "300",
                "--later-directions",
                "40",
                "--bounces",
                "4",
                "--light-groups",
            ],
        );
    }

    #[test]
    fn bad_input_stops_every_rank_with_one_error_line() {
        let dir = tempfile::tempdir().unwrap();
        let out = mpirun(
            dir.path(),
            3,
            &["solve", "no-such-scene.toml", "-o", "x.ply"],
        );
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(one_error_line(&out).contains("no-such-scene.toml"));
        // Found by rank 0 alone (only it writes), before any work: the others stop too.
        let out = mpirun(
            dir.path(),
            2,
            &["solve", "cornell", "-o", "no/such/dir/x.ply"],
        );
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(one_error_line(&out).contains("no/such/dir"));
        assert!(!dir.path().join("x.ply").exists());
        // Only solve and render share their work; the rest would run once a rank.
        let out = wait(spawn(dir.path(), &[(2, &["scenes"])]));
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(one_error_line(&out).contains("voxrad scenes: runs on one process"));
    }

    #[test]
    fn ranks_of_different_scenes_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let base = ["solve", "cornell", "-o", "x.ply", "--threads", "1"];
        let mut other = base.to_vec();
        other.extend(["--resolution", "21"]);
        let out = wait(spawn(dir.path(), &[(1, &base), (1, &other)]));
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        let line = one_error_line(&out);
        assert!(line.contains("rank 1 differs from rank 0"), "{line}");
        assert!(!dir.path().join("x.ply").exists());
    }

    #[test]
    fn checkpoints_resume_across_rank_counts() {
        let dir = tempfile::tempdir().unwrap();
        let flags = [
            "solve",
            "cornell",
            "-q",
            "--resolution",
            "20",
            "--directions",
            "200",
        ];
        fn with<'a>(flags: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
            [flags, extra].concat()
        }
        let with = |extra: &[&'static str]| with(&flags, extra);
        // Two bounces on two ranks, the rest on one process and on three ranks.
        let out = mpirun(
            dir.path(),
            2,
            &with(&["--bounces", "2", "--checkpoint", "c.ckpt", "-o", "a.ply"]),
        );
        assert_ok(&out);
        let resume = with(&["--bounces", "4", "--resume", "c.ckpt"]);
        assert_ok(&voxrad(
            dir.path(),
            &[&resume[..], &["-o", "b.ply", "--npy", "one"]].concat(),
        ));
        let out = mpirun(
            dir.path(),
            3,
            &[&resume[..], &["-o", "c.ply", "--npy", "three"]].concat(),
        );
        assert_ok(&out);
        assert_ok(&voxrad(
            dir.path(),
            &with(&["--bounces", "4", "-o", "d.ply", "--npy", "fresh"]),
        ));
        let fresh = arrays(&dir.path().join("fresh"));
        for name in ["one", "three"] {
            let resumed = arrays(&dir.path().join(name));
            close(&resumed[0], &fresh[0], name);
            close(&resumed[1], &fresh[1], name);
        }
    }

    /// A long solve on two ranks, started with a checkpoint; returns once one is saved.
    fn long_job(dir: &Path) -> Child {
        long_job_saving(dir, "c.ckpt")
    }

    fn long_job_saving(dir: &Path, checkpoint: &str) -> Child {
        let args = [
            "solve",
            "cornell",
            "--resolution",
            "40",
            "--directions",
            "4000",
            "--bounces",
            "50",
            "--threads",
            "1",
            "--checkpoint",
            checkpoint,
            "-o",
            "x.ply",
        ];
        let child = spawn(dir, &[(2, &args)]);
        let start = Instant::now();
        while !dir.join(checkpoint).exists() {
            assert!(start.elapsed() < LIMIT, "no checkpoint written");
            std::thread::sleep(Duration::from_millis(50));
        }
        child
    }

    /// The pids of the job's voxrad ranks (mpirun's children).
    fn ranks_of(mpirun: u32) -> Vec<i32> {
        let mut pids = Vec::new();
        for entry in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
                continue;
            };
            // pid (comm) state ppid ...
            let Some((head, rest)) = stat.rsplit_once(") ") else {
                continue;
            };
            let ppid: u32 = rest.split(' ').nth(1).unwrap_or("0").parse().unwrap_or(0);
            if ppid == mpirun && head.ends_with("(voxrad") {
                pids.push(entry.file_name().to_string_lossy().parse().unwrap());
            }
        }
        pids
    }

    #[test]
    fn sigterm_ends_the_job_with_143_and_keeps_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let child = long_job(dir.path());
        // As Slurm does at the time limit: every task gets SIGTERM.
        let ranks = ranks_of(child.id());
        assert_eq!(ranks.len(), 2, "two ranks expected");
        for pid in ranks {
            unsafe { libc_kill(pid, 15) };
        }
        let out = wait(child);
        assert_eq!(out.status.code(), Some(143), "{}", stderr(&out));
        assert!(one_error_line(&out).contains("SIGTERM"));
        assert!(!dir.path().join("x.ply").exists());
        // The checkpoint left is whole: a plain run resumes from it.
        let out = voxrad(
            dir.path(),
            &[
                "solve",
                "cornell",
                "-q",
                "--resolution",
                "40",
                "--directions",
                "4000",
                "--bounces",
                "50",
                "--resume",
                "c.ckpt",
                "--tolerance",
                "0.9",
                "-o",
                "y.ply",
            ],
        );
        assert_ok(&out);
    }

    #[test]
    fn a_killed_rank_fails_the_job_fast() {
        let dir = tempfile::tempdir().unwrap();
        let child = long_job(dir.path());
        let ranks = ranks_of(child.id());
        let start = Instant::now();
        unsafe { libc_kill(*ranks.last().unwrap(), 9) };
        let out = wait(child);
        assert!(!out.status.success());
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "took {:?}",
            start.elapsed()
        );
    }

    #[test]
    fn rank_0_failing_mid_run_ends_the_job_with_its_error() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let child = long_job_saving(dir.path(), "sub/c.ckpt");
        // The next checkpoint cannot be written: rank 0 fails while rank 1 waits for it.
        std::fs::remove_dir_all(dir.path().join("sub")).unwrap();
        let start = Instant::now();
        let out = wait(child);
        assert!(!out.status.success());
        assert!(one_error_line(&out).contains("c.ckpt"));
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "took {:?}",
            start.elapsed()
        );
    }

    #[test]
    fn render_on_two_ranks_writes_one_image() {
        let dir = tempfile::tempdir().unwrap();
        let args = [
            "render",
            "cornell",
            "-q",
            "--resolution",
            "16",
            "--directions",
            "100",
            "--bounces",
            "1",
            "--width",
            "64",
            "--height",
            "48",
            "-o",
            "r.png",
        ];
        let out = mpirun(dir.path(), 2, &args);
        assert_ok(&out);
        let image = image::open(dir.path().join("r.png")).unwrap();
        assert_eq!((image.width(), image.height()), (64, 48));
    }

    unsafe extern "C" {
        #[link_name = "kill"]
        fn libc_kill(pid: i32, signal: i32) -> i32;
    }
}
