//! Reading the LASA MAT-files: checks of the MATLAB 5 header and top-level elements, inflation
//! of the compressed ones (with a size cap), parsing by `matrw` with its panics caught, and
//! extraction of `demos` as positions.

use super::{DEMOS_PER_SHAPE, SAMPLES_PER_DEMO};
use matrw::{MatFile, MatVariable, MatlabType};
use std::io::Read;

/// Largest total size the compressed elements of one file may inflate to (originals: ~0.5 MB).
const MAX_INFLATED_BYTES: usize = 64 << 20;

/// Size of a MAT-file header.
const HEADER_BYTES: usize = 128;

/// MAT-file data types of the top-level elements.
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// Parses a MATLAB 5 MAT-file: header checks and inflation here, the rest by `matrw`.
pub(super) fn parse_mat(bytes: &[u8]) -> std::result::Result<MatFile, String> {
    let plain = inflate(bytes)?;
    match std::panic::catch_unwind(|| matrw::load_matfile_from_u8(&plain)) {
        Ok(Ok(mat)) => Ok(mat),
        Ok(Err(e)) => {
            let msg = e.to_string();
            let first = msg.lines().next().unwrap_or("").trim();
            let first: String = first.chars().take(200).collect();
            Err(format!("the MAT-file parser rejected it: {first}"))
        }
        Err(_) => Err("its contents are malformed (the MAT-file parser failed on them)".into()),
    }
}

/// Checks the header and the top-level element tags, and returns the file with a canonical
/// header and every compressed element inflated (so `matrw` meets no zlib data at all).
fn inflate(bytes: &[u8]) -> std::result::Result<Vec<u8>, String> {
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    if bytes.starts_with(b"MATLAB 7.3 MAT-file") {
        return Err("it is a MATLAB 7.3 (HDF5) MAT-file; only versions 5 to 7 are read".into());
    }
    if !bytes.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err("it is not a MATLAB 5 MAT-file (no \"MATLAB 5.0 MAT-file\" header)".into());
    }
    if bytes.len() < HEADER_BYTES {
        return Err(format!(
            "it is truncated: {} bytes, less than the {HEADER_BYTES}-byte header",
            bytes.len()
        ));
    }
    let little = match &bytes[126..128] {
        b"IM" => true,
        b"MI" => false,
        other => {
            return Err(format!(
                "unknown byte-order mark {other:?} (expected \"IM\" or \"MI\")"
            ));
        }
    };
    let u32_at = |p: usize| {
        let b: [u8; 4] = bytes[p..p + 4].try_into().expect("4 bytes");
        if little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        }
    };
    let version = if little {
        u16::from_le_bytes([bytes[124], bytes[125]])
    } else {
        u16::from_be_bytes([bytes[124], bytes[125]])
    };
    if version != 0x0100 {
        return Err(format!(
            "unknown MAT-file version {version:#06x} (expected 0x0100)"
        ));
    }

    // Canonical header: the text `matrw` expects, no subsystem offset, the original flags.
    let mut out = Vec::with_capacity(bytes.len().saturating_mul(2).min(MAX_INFLATED_BYTES));
    let text = b"MATLAB 5.0 MAT-file, written by LASA reader";
    out.extend_from_slice(text);
    out.resize(116, b' ');
    out.extend_from_slice(&[0; 8]);
    out.extend_from_slice(&bytes[124..128]);

    let mut pos = HEADER_BYTES;
    while pos < bytes.len() {
        let left = bytes.len() - pos;
        if left < 8 {
            return Err(format!("it is truncated: {left} stray bytes at its end"));
        }
        let (ty, n) = (u32_at(pos), u32_at(pos + 4) as usize);
        let body_end = pos
            .checked_add(8)
            .and_then(|p| p.checked_add(n))
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| {
                format!(
                    "it is truncated: the element at byte {pos} claims {n} bytes, {} remain",
                    left - 8
                )
            })?;
        match ty {
            MI_COMPRESSED => {
                let room = MAX_INFLATED_BYTES.saturating_sub(out.len());
                let mut decoder =
                    flate2::read::ZlibDecoder::new(&bytes[pos + 8..body_end]).take(room as u64 + 1);
                decoder.read_to_end(&mut out).map_err(|e| {
                    format!("its compressed element at byte {pos} is corrupt ({e})")
                })?;
                if out.len() > MAX_INFLATED_BYTES {
                    return Err(format!(
                        "its compressed elements inflate to more than {MAX_INFLATED_BYTES} bytes"
                    ));
                }
            }
            MI_MATRIX => {
                if out.len() + (body_end - pos) > MAX_INFLATED_BYTES {
                    return Err(format!("its elements exceed {MAX_INFLATED_BYTES} bytes"));
                }
                out.extend_from_slice(&bytes[pos..body_end]);
            }
            other => {
                return Err(format!(
                    "unexpected top-level data element of type {other} at byte {pos} \
                     (expected 14, a matrix, or 15, compressed)"
                ));
            }
        }
        pos = body_end;
    }
    Ok(out)
}

/// `demos` as positions: a 1×7 cell of structs, each with `pos` 2×1000 finite doubles.
pub(super) fn demos_of(mat: &MatFile) -> std::result::Result<Vec<Vec<[f64; 2]>>, String> {
    if !mat.contains("demos") {
        let names: Vec<&str> = mat.iter().map(|(k, _)| k.as_str()).collect();
        return Err(format!(
            "it has no variable `demos` (variables: {})",
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        ));
    }
    let MatVariable::CellArray(cell) = &mat["demos"] else {
        return Err(format!(
            "`demos` is {}, not a cell array",
            kind(&mat["demos"])
        ));
    };
    let want = [1, DEMOS_PER_SHAPE];
    if cell.dim != want || cell.value.len() != DEMOS_PER_SHAPE {
        return Err(format!(
            "`demos` is a {} cell, expected {}",
            dims(&cell.dim),
            dims(&want)
        ));
    }
    cell.value
        .iter()
        .enumerate()
        .map(|(i, demo)| {
            let at = format!("demos{{{}}}", i + 1);
            let MatVariable::Structure(s) = demo else {
                return Err(format!("{at} is {}, not a 1x1 struct", kind(demo)));
            };
            let pos = s.get("pos").ok_or_else(|| {
                format!(
                    "{at} has no field `pos` (fields: {})",
                    s.fieldnames().join(", ")
                )
            })?;
            positions(pos).map_err(|why| format!("{at}.pos {why}"))
        })
        .collect()
}

/// A 2×1000 real, finite double matrix as (x, y) samples (column-major: x, y, x, y, ...).
fn positions(pos: &MatVariable) -> std::result::Result<Vec<[f64; 2]>, String> {
    let MatVariable::NumericArray(a) = pos else {
        return Err(format!("is {}, not a numeric matrix", kind(pos)));
    };
    let want = [2, SAMPLES_PER_DEMO];
    if a.dim != want {
        return Err(format!("is {}, expected {}", dims(&a.dim), dims(&want)));
    }
    if a.is_complex() {
        return Err("is complex, expected real".into());
    }
    let MatlabType::F64(v) = &a.value else {
        return Err("is not of class double".into());
    };
    if v.len() != 2 * SAMPLES_PER_DEMO {
        return Err(format!(
            "holds {} values, expected {}",
            v.len(),
            2 * SAMPLES_PER_DEMO
        ));
    }
    if let Some(j) = v.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "({}, {}) = {} is not finite",
            j % 2 + 1,
            j / 2 + 1,
            v[j]
        ));
    }
    Ok(v.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
}

/// What kind of MATLAB value `v` is, for messages.
fn kind(v: &MatVariable) -> &'static str {
    match v {
        MatVariable::NumericArray(_) => "a numeric array",
        MatVariable::SparseArray(_) => "a sparse array",
        MatVariable::StructureArray(_) => "a struct array",
        MatVariable::CellArray(_) => "a cell array",
        MatVariable::Structure(_) => "a struct",
        MatVariable::Null => "missing",
        _ => "an unsupported value",
    }
}

/// Dimensions as MATLAB prints them: `2x1000`.
fn dims(d: &[usize]) -> String {
    d.iter().map(usize::to_string).collect::<Vec<_>>().join("x")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::lasa::read_shape;
    use crate::tasks::lasa::tests::{TempDir, err_text};
    use matrw::{CellArray, NumericArray, matvar, save_matfile_v7};
    use std::path::Path;

    fn numeric(dim: Vec<usize>, v: Vec<f64>) -> MatVariable {
        MatVariable::NumericArray(NumericArray::new(dim, MatlabType::from(v), None).unwrap())
    }

    /// Demo `d` of a synthetic shape: `n` samples on a curve ending at (0, 0).
    fn synthetic_demo(d: usize, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let s = 1.0 - i as f64 / (n - 1) as f64;
                [-30.0 * s + d as f64 * s, 10.0 * (3.0 * s).sin()]
            })
            .collect()
    }

    /// A MAT-file like the LASA ones: `dt` and `demos`, a cell of structs {pos, dt}.
    fn write_lasa_like(
        path: &Path,
        n_demos: usize,
        pos_of: impl Fn(usize) -> MatVariable,
        compress: bool,
    ) {
        let demos: Vec<MatVariable> = (0..n_demos)
            .map(|d| {
                let pos = pos_of(d);
                matvar!({ pos: pos, dt: 0.005 })
            })
            .collect();
        let cell = MatVariable::CellArray(CellArray::new(vec![1, n_demos], demos).unwrap());
        let mut mat = MatFile::new();
        mat.insert("dt", matvar!(0.005));
        mat.insert("demos", cell);
        save_matfile_v7(path.to_str().unwrap(), mat, compress).unwrap();
    }

    fn pos_matrix(demo: &[[f64; 2]]) -> MatVariable {
        numeric(vec![2, demo.len()], demo.as_flattened().to_vec())
    }

    fn good_file(path: &Path, compress: bool) {
        write_lasa_like(
            path,
            DEMOS_PER_SHAPE,
            |d| pos_matrix(&synthetic_demo(d, SAMPLES_PER_DEMO)),
            compress,
        );
    }

    #[test]
    fn reads_a_synthetic_lasa_file_compressed_or_not() {
        let tmp = TempDir::new("good");
        for compress in [true, false] {
            let path = tmp.path(&format!("Synthetic_{compress}.mat"));
            good_file(&path, compress);
            let shape = read_shape(&path).unwrap();
            assert_eq!(shape.name, format!("Synthetic_{compress}"));
            assert_eq!(shape.demos.len(), DEMOS_PER_SHAPE);
            for d in 0..DEMOS_PER_SHAPE {
                assert_eq!(
                    shape.demo(d).unwrap(),
                    &synthetic_demo(d, SAMPLES_PER_DEMO)[..]
                );
            }
        }
    }

    #[test]
    fn empty_garbage_and_truncated_files_are_errors() {
        let tmp = TempDir::new("garbage");
        let cases: Vec<(&str, Vec<u8>, &str)> = vec![
            ("empty.mat", vec![], "empty"),
            (
                "garbage.mat",
                (0..5000u32).map(|i| (i * 7919 % 251) as u8).collect(),
                "not a MATLAB 5",
            ),
            ("text.mat", b"hello, world\n".to_vec(), "not a MATLAB 5"),
            (
                "short.mat",
                b"MATLAB 5.0 MAT-file, truncated".to_vec(),
                "truncated",
            ),
            (
                "v73.mat",
                [b"MATLAB 7.3 MAT-file, ".as_slice(), &[b' '; 200]].concat(),
                "7.3",
            ),
        ];
        for (file, bytes, expect) in cases {
            let path = tmp.path(file);
            std::fs::write(&path, &bytes).unwrap();
            let msg = err_text(read_shape(&path));
            assert!(msg.contains(expect), "{file}: {msg}");
            assert!(msg.contains(&path.display().to_string()), "{file}: {msg}");
        }

        // A good file cut short, and one with its compressed data damaged.
        let good = tmp.path("good.mat");
        good_file(&good, true);
        let bytes = std::fs::read(&good).unwrap();
        for cut in [129, 200, bytes.len() / 2, bytes.len() - 1] {
            let path = tmp.path("cut.mat");
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let msg = err_text(read_shape(&path));
            assert!(msg.contains("truncated"), "cut at {cut}: {msg}");
        }
        let mut damaged = bytes.clone();
        let mid = damaged.len() / 2;
        damaged[mid] ^= 0xff;
        let path = tmp.path("damaged.mat");
        std::fs::write(&path, &damaged).unwrap();
        let msg = err_text(read_shape(&path));
        assert!(msg.contains("corrupt"), "{msg}");
    }

    /// Random damage to compressed and uncompressed files never panics (errors or, rarely,
    /// a file that still reads): the parser's own panics are caught.
    #[test]
    fn damaged_files_never_panic() {
        let tmp = TempDir::new("fuzz");
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for compress in [true, false] {
            let good = tmp.path("good.mat");
            good_file(&good, compress);
            let bytes = std::fs::read(&good).unwrap();
            let path = tmp.path("bad.mat");
            for round in 0..150 {
                let mut b = bytes.clone();
                if round % 3 == 0 {
                    b.truncate(next() as usize % b.len());
                } else {
                    // Flips in the element headers (first 600 bytes) or anywhere.
                    let range = if round % 3 == 1 {
                        600
                    } else {
                        b.len() - HEADER_BYTES
                    };
                    for _ in 0..1 + next() % 3 {
                        let p = HEADER_BYTES + next() as usize % range;
                        b[p] = next() as u8;
                    }
                }
                std::fs::write(&path, &b).unwrap();
                if let Ok(shape) = read_shape(&path) {
                    assert_eq!(shape.demos.len(), DEMOS_PER_SHAPE);
                }
            }
        }
    }

    #[test]
    fn wrong_contents_are_errors() {
        let tmp = TempDir::new("contents");
        let demo = synthetic_demo(0, SAMPLES_PER_DEMO);

        // No `demos` at all.
        let path = tmp.path("no_demos.mat");
        let mut mat = MatFile::new();
        mat.insert("dt", matvar!(0.005));
        save_matfile_v7(path.to_str().unwrap(), mat, true).unwrap();
        let msg = err_text(read_shape(&path));
        assert!(
            msg.contains("no variable `demos`") && msg.contains("dt"),
            "{msg}"
        );

        // `demos` is a matrix, not a cell.
        let path = tmp.path("numeric_demos.mat");
        let mut mat = MatFile::new();
        mat.insert("demos", pos_matrix(&demo));
        save_matfile_v7(path.to_str().unwrap(), mat, true).unwrap();
        let msg = err_text(read_shape(&path));
        assert!(msg.contains("not a cell array"), "{msg}");

        // Six demos instead of seven.
        let path = tmp.path("six.mat");
        write_lasa_like(&path, 6, |_| pos_matrix(&demo), true);
        let msg = err_text(read_shape(&path));
        assert!(msg.contains("1x6 cell, expected 1x7"), "{msg}");

        // A cell of numbers rather than structs.
        let path = tmp.path("cell_of_numbers.mat");
        let cell = CellArray::new(vec![1, 7], (0..7).map(|_| pos_matrix(&demo)).collect());
        let mut mat = MatFile::new();
        mat.insert("demos", MatVariable::CellArray(cell.unwrap()));
        save_matfile_v7(path.to_str().unwrap(), mat, false).unwrap();
        let msg = err_text(read_shape(&path));
        assert!(
            msg.contains("demos{1} is a numeric array, not a 1x1 struct"),
            "{msg}"
        );

        // Structs without `pos`.
        let path = tmp.path("no_pos.mat");
        let demos = (0..7).map(|_| matvar!({ vel: 1.0 })).collect();
        let mut mat = MatFile::new();
        mat.insert(
            "demos",
            MatVariable::CellArray(CellArray::new(vec![1, 7], demos).unwrap()),
        );
        save_matfile_v7(path.to_str().unwrap(), mat, true).unwrap();
        let msg = err_text(read_shape(&path));
        assert!(
            msg.contains("demos{1} has no field `pos` (fields: vel)"),
            "{msg}"
        );

        // `pos` of the wrong shapes.
        for (dim, bad) in [
            (vec![3, 1000], "3x1000"),
            (vec![2, 999], "2x999"),
            (vec![1000, 2], "1000x2"),
        ] {
            let path = tmp.path("bad_shape.mat");
            let len = dim[0] * dim[1];
            write_lasa_like(
                &path,
                7,
                |d| {
                    if d == 4 {
                        numeric(dim.clone(), vec![1.0; len])
                    } else {
                        pos_matrix(&demo)
                    }
                },
                true,
            );
            let msg = err_text(read_shape(&path));
            assert!(
                msg.contains(&format!("demos{{5}}.pos is {bad}, expected 2x1000")),
                "{msg}"
            );
        }

        // `pos` of another class than double.
        let path = tmp.path("uint8_pos.mat");
        write_lasa_like(
            &path,
            7,
            |_| {
                let v = MatlabType::from(vec![3u8; 2 * SAMPLES_PER_DEMO]);
                MatVariable::NumericArray(NumericArray::new(vec![2, 1000], v, None).unwrap())
            },
            true,
        );
        let msg = err_text(read_shape(&path));
        assert!(msg.contains("demos{1}.pos is not of class double"), "{msg}");

        // `pos` holding text.
        let path = tmp.path("text_pos.mat");
        write_lasa_like(&path, 7, |_| matvar!("not numbers"), true);
        let msg = err_text(read_shape(&path));
        assert!(msg.contains("demos{1}.pos is 1x11"), "{msg}");

        // A non-finite value.
        for bad in [f64::NAN, f64::INFINITY] {
            let path = tmp.path("nan.mat");
            write_lasa_like(
                &path,
                7,
                |d| {
                    let mut v = demo.clone();
                    if d == 2 {
                        v[10][1] = bad;
                    }
                    pos_matrix(&v)
                },
                true,
            );
            let msg = err_text(read_shape(&path));
            assert!(
                msg.contains("demos{3}.pos (2, 11)") && msg.contains("not finite"),
                "{msg}"
            );
        }
    }
}
