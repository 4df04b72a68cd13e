//! Run statistics as JSON (`--stats`): sizes, timings, memory and the flux per bounce,
//! so that runs can be compared and regressions in time or memory caught by scripts.

use std::path::Path;

use crate::base::error::{Error, Result};
use crate::base::files::write_atomic;

/// Wall-clock seconds of each phase of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Seconds {
    /// Voxelising the scene.
    pub voxelize: f64,
    /// Solving: the direct light, the sun and the bounces.
    pub solve: f64,
    /// The whole run, outputs included.
    pub total: f64,
}

/// What a run did and what it cost, written as JSON by `--stats` so runs can be compared
/// and regressions in time or memory caught by scripts.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Surface voxels.
    pub voxels: usize,
    /// Sphere directions used by the solver.
    pub directions: usize,
    /// Sphere directions of the light reflected twice or more (`--later-directions`); absent
    /// when every bounce used `directions`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub later_directions: Option<usize>,
    /// Shadow rays per side towards small emitters (`--directions-scheme direct`); 0 when
    /// the directions carried all the light.
    pub shadow_rays: u32,
    /// Bounces computed.
    pub bounces: u32,
    /// Voxels along the longest side of the scene bounds.
    pub resolution: u32,
    /// Edge of one voxel, scene units.
    pub voxel_size: f64,
    /// Wall-clock seconds of each phase.
    pub seconds: Seconds,
    /// Peak resident set size of the process ([`peak_rss_bytes`](crate::base::memory::peak_rss_bytes)).
    pub peak_rss_bytes: u64,
    /// The memory the run was estimated to need beforehand
    /// ([`estimated_solve_bytes`](crate::transport::memory::estimated_solve_bytes) and the image).
    pub estimated_bytes: u64,
    /// Total power leaving all surfaces after each bounce (index 0 is emission).
    pub bounce_flux: Vec<[f64; 3]>,
    /// Per bounce from the first, the relative change of each channel's flux, which is
    /// also the relative L1 residual ([`Solution::bounce_residuals`](crate::transport::solution::Solution::bounce_residuals)).
    pub bounce_residual: Vec<[f64; 3]>,
    /// The estimate of the bounces not computed, with `--remainder`.
    pub remainder: Option<crate::transport::solution::Remainder>,
    /// The share of the line sweep's receiver visits that its fast tier served whole
    /// ([`Solution::fast_tier_share`](crate::transport::solution::Solution::fast_tier_share)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fast_tier_share: Option<f64>,
    /// Power from emitters, from outside (sky, sun), absorbed, and escaping.
    pub power: Option<crate::transport::solution::PowerBalance>,
    /// The scale of a false-colour render (`render --false-color`), absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub false_colour: Option<FalseColourScale>,
    /// A solve shared by the ranks of a cluster: how many, and where each one's time
    /// went; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cluster: Option<ClusterStats>,
}

/// The ranks of a cluster solve and where each one's solve time went.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ClusterStats {
    /// Ranks of the job.
    pub ranks: usize,
    /// Per rank, in rank order.
    pub per_rank: Vec<RankSeconds>,
}

/// Where one rank's solve time went, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct RankSeconds {
    /// Sweeping its own direction pairs and shooting its own shadow rays.
    pub compute: f64,
    /// Waiting at the end of a pass for the slowest rank.
    pub wait: f64,
    /// Moving and adding the sums once every rank was there.
    pub communicate: f64,
}

/// The irradiance range a false-colour image's colour map spans, W/m².
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct FalseColourScale {
    /// Irradiance at the bottom of the colour map.
    pub min: f32,
    /// Irradiance at the top of the colour map.
    pub max: f32,
    /// `"linear"` or `"log"`.
    pub scale: &'static str,
}

/// Write `stats` as pretty-printed JSON.
pub fn write_stats(path: &Path, stats: &Stats) -> Result<()> {
    let json = serde_json::to_vec_pretty(stats)
        .map_err(|e| Error::Other(format!("{}: JSON encoding failed: {e}", path.display())))?;
    write_atomic(path, |w| {
        w.write_all(&json)?;
        w.write_all(b"\n")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_json() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("stats.json");
        let stats = Stats {
            voxels: 3,
            bounce_flux: vec![[1.0, 2.0, 3.0]],
            ..Stats::default()
        };
        write_stats(&path, &stats).unwrap();
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        for key in [
            "voxels",
            "directions",
            "bounces",
            "resolution",
            "voxel_size",
            "peak_rss_bytes",
            "estimated_bytes",
            "bounce_flux",
        ] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
        for key in ["voxelize", "solve", "total"] {
            assert!(json["seconds"].get(key).is_some(), "missing seconds.{key}");
        }
        assert_eq!(json["bounce_flux"][0][2], 3.0);
    }
}
