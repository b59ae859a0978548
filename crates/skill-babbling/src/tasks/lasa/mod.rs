//! The LASA handwriting data set (S. M. Khansari-Zadeh and A. Billard, IEEE T-RO 2011):
//! reading its original MAT-files and preparing one demonstration as a 2-D trajectory.
//!
//! The data may not be redistributed, so the project keeps no copy: `scripts/fetch-lasa.sh DIR`
//! puts the 30 original files in `DIR` (`DIR/Angle.mat`, ...), and [`load`] reads them from there.
//!
//! Each file is a MATLAB 5 MAT-file holding `demos`, a 1×7 cell of structs whose field `pos` is a
//! 2×1000 double matrix (row 1 x, row 2 y); every demonstration ends exactly at (0, 0). The MAT
//! parsing is done by the `matrw` crate; the file is first checked and its zlib-compressed
//! elements inflated here (with a size cap), so that truncated or corrupt files give an error
//! rather than reaching the parser's `unwrap`s. Any panic the parser still raises on a malformed
//! file is caught and returned as an error too.
//!
//! [`preprocess`] applies the paper's normalisation: a similarity transform taking the
//! demonstration's start to (−1, 0) and its end to (0, 0), an optional mirror, and resampling.

mod mat;

use crate::error::{Error, Result, check};
use mat::{demos_of, parse_mat};
use std::path::Path;

/// The 30 shapes of the data set, by file name (`<name>.mat`).
pub const SHAPES: [&str; 30] = [
    "Angle",
    "BendedLine",
    "CShape",
    "DoubleBendedLine",
    "GShape",
    "JShape",
    "JShape_2",
    "Khamesh",
    "LShape",
    "Leaf_1",
    "Leaf_2",
    "Line",
    "Multi_Models_1",
    "Multi_Models_2",
    "Multi_Models_3",
    "Multi_Models_4",
    "NShape",
    "PShape",
    "RShape",
    "Saeghe",
    "Sharpc",
    "Sine",
    "Snake",
    "Spoon",
    "Sshape",
    "Trapezoid",
    "WShape",
    "Worm",
    "Zshape",
    "heee",
];

/// Demonstrations per shape (`demos` is a 1×7 cell).
pub const DEMOS_PER_SHAPE: usize = 7;

/// Samples per demonstration (`pos` is 2×1000).
pub const SAMPLES_PER_DEMO: usize = 1000;

/// The script that fetches the data set, named in the errors for a missing file.
const FETCH_SCRIPT: &str = "scripts/fetch-lasa.sh";

/// Largest file read (the originals are about 360 KB each).
const MAX_FILE_BYTES: u64 = 64 << 20;

/// One shape of the data set: its demonstrations as (x, y) samples in the data's own units.
#[derive(Clone, Debug, PartialEq)]
pub struct LasaShape {
    /// The shape's name (the file name without `.mat`).
    pub name: String,
    /// The demonstrations, each a sequence of (x, y) positions.
    pub demos: Vec<Vec<[f64; 2]>>,
}

impl LasaShape {
    /// Demonstration `i` (0-based), or an error if the shape has no such demonstration.
    pub fn demo(&self, i: usize) -> Result<&[[f64; 2]]> {
        self.demos.get(i).map(Vec::as_slice).ok_or_else(|| {
            Error::setting(
                "demo index",
                i,
                format!(
                    "< {} (shape `{}` has {} demonstrations, numbered from 0)",
                    self.demos.len(),
                    self.name,
                    self.demos.len()
                ),
            )
        })
    }
}

/// Reads shape `name` (one of [`SHAPES`]) from `dir/<name>.mat`.
///
/// An unknown name is an error that lists the valid ones; a missing file is an error that names
/// the path and says how to fetch the data set.
pub fn load(dir: &Path, name: &str) -> Result<LasaShape> {
    if !SHAPES.contains(&name) {
        let hint = SHAPES
            .iter()
            .find(|s| s.eq_ignore_ascii_case(name))
            .map(|s| format!(" (did you mean `{s}`? names are case-sensitive)"))
            .unwrap_or_default();
        return Err(Error::setting(
            "LASA shape",
            format!("{name:?}"),
            format!("one of the 30 LASA shapes: {}{hint}", SHAPES.join(", ")),
        ));
    }
    read_shape(&dir.join(format!("{name}.mat")))
}

/// Reads one original LASA MAT-file: `demos`, a 1×7 cell of structs with field `pos` (2×1000,
/// finite doubles; row 1 x, row 2 y). The shape's name is the file name without its extension.
pub fn read_shape(path: &Path) -> Result<LasaShape> {
    let bytes = read_file(path)?;
    let mat = parse_mat(&bytes).map_err(|why| bad_file(path, why))?;
    let demos = demos_of(&mat).map_err(|why| bad_file(path, why))?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(LasaShape { name, demos })
}

/// Normalises demonstration `demo` and resamples it to `k` samples.
///
/// 1. The similarity transform (rotation, uniform scale and translation; never a reflection)
///    that takes the first sample to (−1, 0) and the last to (0, 0), both exactly.
/// 2. If `mirror`, y → −y (so the start and end stay where they are).
/// 3. `k` samples evenly spaced in time: sample j lies at index j·(n−1)/(k−1) of the n original
///    samples, linearly interpolated between its two neighbours; the first and last samples are
///    the transformed start and end themselves.
///
/// Each returned sample is `vec![x, y]`. The transform is applied after the (linear) resampling,
/// which gives the same points as the other order up to rounding and keeps the end points exact.
///
/// Errors: `k` < 2, fewer than 2 samples, a non-finite value, or a start that coincides with the
/// end (no transform maps a single point to two).
pub fn preprocess(demo: &[[f64; 2]], k: usize, mirror: bool) -> Result<Vec<Vec<f64>>> {
    check::at_least("k", k, 2)?;
    check::at_least("demo length", demo.len(), 2)?;
    check::finite("demo sample", demo.as_flattened())?;
    let n = demo.len();
    let (start, end) = (demo[0], demo[n - 1]);
    let (vx, vy) = (start[0] - end[0], start[1] - end[1]);
    let norm2 = vx * vx + vy * vy;
    // Relative to the demo's size, so that a start equal to the end up to rounding is caught too.
    let extent = demo
        .iter()
        .map(|p| (p[0] - end[0]).hypot(p[1] - end[1]))
        .fold(0.0, f64::max);
    if norm2 == 0.0
        || norm2.sqrt() <= 1e-12 * extent
        || !norm2.is_finite()
        || !(1.0 / norm2).is_finite()
    {
        return Err(Error::setting(
            "demo start",
            format!("{start:?} (end {end:?})"),
            "distinct from the demo's end: the start-to-(-1, 0), end-to-(0, 0) transform is undefined",
        ));
    }
    // As complex numbers: z' = −(z − end) / (start − end) = −(z − end)·conj(v) / |v|², with
    // v = start − end. Written this way the start maps to exactly (−1, 0): its numerators are
    // −|v|² (computed as `norm2` is) and vy·vx − vx·vy = 0.
    let transform = |p: [f64; 2]| -> Vec<f64> {
        let (x, y) = (p[0] - end[0], p[1] - end[1]);
        let tx = -(vx * x + vy * y) / norm2;
        let ty = (vy * x - vx * y) / norm2;
        // 0.0 − y rather than −y: the mirrored start and end keep a y of +0.0, not −0.0.
        vec![tx, if mirror { 0.0 - ty } else { ty }]
    };
    let span = n - 1;
    let steps = k - 1;
    Ok((0..k)
        .map(|j| {
            // Exact integer position: index i plus the fraction rem/steps.
            let num = j * span;
            let (i, rem) = (num / steps, num % steps);
            let p = if rem == 0 {
                demo[i]
            } else {
                let f = rem as f64 / steps as f64;
                let (p0, p1) = (demo[i], demo[i + 1]);
                [p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1])]
            };
            transform(p)
        })
        .collect())
}

/// The file's bytes, or an error naming the path (and the fetch script if it is missing).
fn read_file(path: &Path) -> Result<Vec<u8>> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.display().to_string(),
        _ => ".".to_string(),
    };
    let fetch_hint = format!("fetch the LASA data set with `{FETCH_SCRIPT} {dir}`");
    let meta = std::fs::metadata(path).map_err(|e| {
        let what = if e.kind() == std::io::ErrorKind::NotFound {
            format!("an existing file (it does not exist: {fetch_hint})")
        } else {
            format!("a readable file ({e}; {fetch_hint})")
        };
        Error::setting("LASA file", path.display(), what)
    })?;
    if !meta.is_file() {
        return Err(Error::setting(
            "LASA file",
            path.display(),
            format!("a regular file, not a directory or other kind of file ({fetch_hint})"),
        ));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(bad_file(
            path,
            format!(
                "it has {} bytes, more than the {MAX_FILE_BYTES} read (a LASA file has about 360 KB)",
                meta.len()
            ),
        ));
    }
    std::fs::read(path).map_err(|e| {
        Error::setting(
            "LASA file",
            path.display(),
            format!("a readable file ({e})"),
        )
    })
}

/// The error for a file that exists but is not a valid LASA MAT-file.
fn bad_file(path: &Path, why: String) -> Error {
    Error::setting(
        "LASA file",
        path.display(),
        format!("a LASA MAT-file (`demos`: 1x7 cell of structs with field `pos`, 2x1000): {why}"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A fresh directory under the system's temp dir, removed when dropped.
    pub(super) struct TempDir(pub(super) PathBuf);

    impl TempDir {
        pub(super) fn new(tag: &str) -> TempDir {
            let dir = std::env::temp_dir()
                .join(format!("skill-babbling-lasa-{}-{tag}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            TempDir(dir)
        }

        pub(super) fn path(&self, file: &str) -> PathBuf {
            self.0.join(file)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    pub(super) fn err_text<T: std::fmt::Debug>(r: Result<T>) -> String {
        r.expect_err("expected an error").to_string()
    }

    #[test]
    fn demo_index_out_of_range_is_an_error() {
        let shape = LasaShape {
            name: "Two".into(),
            demos: vec![vec![[0.0, 0.0]; 3]; 2],
        };
        assert!(shape.demo(1).is_ok());
        let msg = err_text(shape.demo(2));
        assert!(msg.contains("demo index") && msg.contains("< 2"), "{msg}");
    }

    #[test]
    fn missing_file_names_the_path_and_the_fetch_script() {
        let tmp = TempDir::new("missing");
        let msg = err_text(load(&tmp.0, "Angle"));
        let path = tmp.path("Angle.mat");
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(msg.contains("scripts/fetch-lasa.sh"), "{msg}");
        assert!(msg.contains("does not exist"), "{msg}");
        // A directory in place of the file.
        std::fs::create_dir(&path).unwrap();
        let msg = err_text(read_shape(&path));
        assert!(msg.contains("regular file"), "{msg}");
    }

    #[test]
    fn unknown_shape_lists_all_valid_names() {
        let msg = err_text(load(Path::new("/nonexistent"), "Circle"));
        for name in SHAPES {
            assert!(msg.contains(name), "{name} missing from: {msg}");
        }
        let msg = err_text(load(Path::new("/nonexistent"), "sshape"));
        assert!(msg.contains("did you mean `Sshape`"), "{msg}");
    }

    fn dist(a: &[f64], b: &[f64]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    #[test]
    fn preprocess_maps_start_and_end_exactly_and_scales_uniformly() {
        // A curve from (12, -7) to (3, 5), sampled at uneven spacing.
        let demo: Vec<[f64; 2]> = (0..37)
            .map(|i| {
                let s = (i as f64 / 36.0).powi(2);
                [12.0 - 9.0 * s + 4.0 * (PI_F * s).sin(), -7.0 + 12.0 * s]
            })
            .collect();
        let scale = 1.0 / dist(&demo[0], &demo[36]);
        for mirror in [false, true] {
            // k = n: no interpolation, so every pair of samples keeps its distance times `scale`.
            let out = preprocess(&demo, 37, mirror).unwrap();
            assert_eq!(out.len(), 37);
            assert!(dist(&out[0], &[-1.0, 0.0]) <= 1e-12, "{:?}", out[0]);
            // In fact exactly, by the way the transform is written.
            assert_eq!(out[0], vec![-1.0, 0.0]);
            assert_eq!(out[36], vec![0.0, 0.0]);
            for i in 0..37 {
                for j in [0, 5, 17, 36] {
                    let want = scale * dist(&demo[i], &demo[j]);
                    assert!((dist(&out[i], &out[j]) - want).abs() <= 1e-12, "{i} {j}");
                }
            }
            // No reflection: the orientation of every triangle is kept (flipped if mirrored).
            let cross = |p: &[f64], q: &[f64], r: &[f64]| {
                (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
            };
            for i in 1..36 {
                let before = cross(&demo[0], &demo[i], &demo[36]);
                let after = cross(&out[0], &out[i], &out[36]);
                let sign = if mirror { -1.0 } else { 1.0 };
                assert!(
                    (after - sign * before * scale * scale).abs() <= 1e-12,
                    "{i}"
                );
            }
        }
    }

    const PI_F: f64 = std::f64::consts::PI;

    #[test]
    fn mirror_flips_y_only() {
        let demo: Vec<[f64; 2]> = (0..50)
            .map(|i| {
                let t = i as f64 / 49.0;
                [5.0 + 3.0 * t, -2.0 + (7.0 * t).sin() * t]
            })
            .collect();
        let plain = preprocess(&demo, 20, false).unwrap();
        let mirrored = preprocess(&demo, 20, true).unwrap();
        for (p, m) in plain.iter().zip(&mirrored) {
            assert_eq!(p[0], m[0]);
            assert_eq!(p[1], -m[1]);
        }
        // The start and end stay put, with y = +0.0.
        assert!(mirrored[0][1] == 0.0 && mirrored[0][1].is_sign_positive());
        assert!(mirrored[19][1] == 0.0 && mirrored[19][1].is_sign_positive());
        assert!(plain.iter().any(|p| p[1].abs() > 0.1));
    }

    #[test]
    fn resampling_is_linear_in_time_with_exact_endpoints() {
        // Already normalised: start (-1, 0), end (0, 0), so the transform is the identity and
        // the samples can be checked against the interpolation formula directly.
        let n = 11;
        let demo: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let t = i as f64 / (n - 1) as f64;
                [
                    t - 1.0,
                    if i == 0 || i == n - 1 {
                        0.0
                    } else {
                        (i * i) as f64
                    },
                ]
            })
            .collect();
        for k in [2, 3, 7, 11, 25, 150] {
            let out = preprocess(&demo, k, false).unwrap();
            assert_eq!(out.len(), k);
            assert_eq!(out[0], vec![-1.0, 0.0]);
            assert_eq!(out[k - 1], vec![0.0, 0.0]);
            for (j, p) in out.iter().enumerate() {
                let t = j as f64 * (n - 1) as f64 / (k - 1) as f64;
                let i = (t.floor() as usize).min(n - 2);
                let f = t - i as f64;
                let y = demo[i][1] + f * (demo[i + 1][1] - demo[i][1]);
                let x = demo[i][0] + f * (demo[i + 1][0] - demo[i][0]);
                assert!(
                    (p[0] - x).abs() <= 1e-12 && (p[1] - y).abs() <= 1e-12,
                    "k {k} j {j}"
                );
            }
        }
        // Two samples are enough for the input; downsampling to 2 keeps only start and end.
        let out = preprocess(&[[4.0, 4.0], [4.0, 6.0]], 5, false).unwrap();
        assert_eq!(out[2], vec![-0.5, 0.0]);
    }

    #[test]
    fn preprocess_rejects_bad_input() {
        let demo = [[1.0, 2.0], [3.0, 1.0], [0.0, 0.0]];
        assert!(err_text(preprocess(&demo, 1, false)).contains("`k`"));
        assert!(err_text(preprocess(&demo, 0, false)).contains("`k`"));
        assert!(err_text(preprocess(&demo[..1], 10, false)).contains("demo length"));
        assert!(err_text(preprocess(&[], 10, false)).contains("demo length"));
        let msg = err_text(preprocess(&[[1.0, 2.0], [5.0, 5.0], [1.0, 2.0]], 10, false));
        assert!(msg.contains("distinct from the demo's end"), "{msg}");
        let almost = [[1.0, 2.0], [50.0, 5.0], [1.0, 2.0 + 1e-15]];
        assert!(err_text(preprocess(&almost, 10, false)).contains("distinct"));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let msg = err_text(preprocess(&[[1.0, 2.0], [bad, 5.0], [0.0, 0.0]], 10, false));
            assert!(msg.contains("finite"), "{msg}");
        }
    }

    /// Reads all 30 original files. Needs the data: `scripts/fetch-lasa.sh DIR`, then
    /// `LASA_DIR=DIR cargo test -p skill-babbling --lib lasa -- --ignored`.
    #[test]
    #[ignore = "needs the LASA data: LASA_DIR=DIR after scripts/fetch-lasa.sh DIR"]
    fn reads_all_30_original_files() {
        let dir = std::env::var_os("LASA_DIR")
            .expect("set LASA_DIR to the directory filled by scripts/fetch-lasa.sh DIR");
        let dir = PathBuf::from(dir);
        for name in SHAPES {
            let t = std::time::Instant::now();
            let shape = load(&dir, name).unwrap_or_else(|e| panic!("{name}: {e}"));
            let elapsed = t.elapsed();
            assert_eq!(shape.name, name);
            assert_eq!(shape.demos.len(), DEMOS_PER_SHAPE, "{name}");
            for (d, demo) in shape.demos.iter().enumerate() {
                assert_eq!(demo.len(), SAMPLES_PER_DEMO, "{name} demo {d}");
                // The data's own precision at the end point: exactly zero in every file.
                assert_eq!(demo[SAMPLES_PER_DEMO - 1], [0.0, 0.0], "{name} demo {d}");
                assert!(
                    demo.iter().flatten().all(|v| v.abs() < 100.0),
                    "{name} demo {d}"
                );
                let out = preprocess(demo, 150, false).unwrap();
                assert_eq!(out[0], vec![-1.0, 0.0], "{name} demo {d}");
                assert_eq!(out[149], vec![0.0, 0.0]);
            }
            eprintln!("{name}: read in {elapsed:?}");
        }
        // Values cross-checked against an independent reader (scipy.io.loadmat).
        let angle = load(&dir, "Angle").unwrap();
        assert_eq!(
            angle.demo(0).unwrap()[0],
            [-43.79310344827582, -3.10344827586205]
        );
        let heee = load(&dir, "heee").unwrap();
        assert_eq!(
            heee.demo(0).unwrap()[0],
            [-31.414643271422364, 18.078238109026103]
        );
    }
}
