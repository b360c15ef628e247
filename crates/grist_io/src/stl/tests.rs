//! The STL reader on ASCII and binary files (a binary header that starts with `solid` too),
//! and on the bad files a user can hand it.

use super::*;

const TWO: &str = "solid two
  facet normal 0 0 1
    outer loop
      vertex 0 0 0
      vertex 1 0 0
      vertex 1 1 0
    endloop
  endfacet
  facet normal 0 0 1
    outer loop
      vertex 0 0 0
      vertex 1 1 0
      vertex 0 1 0.5
    endloop
  endfacet
endsolid two
";

fn expected() -> Vec<[DVec3; 3]> {
    vec![
        [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0)],
        [
            DVec3::ZERO,
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.5),
        ],
    ]
}

/// A file in a fresh folder of the temporary directory.
fn file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("grist_stl_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// The binary form of `triangles`, with `header` as the start of its 80-byte header.
fn binary(header: &[u8], triangles: &[[DVec3; 3]]) -> Vec<u8> {
    let mut bytes = vec![b' '; 80];
    bytes[..header.len()].copy_from_slice(header);
    bytes.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        bytes.extend_from_slice(&[0u8; 12]);
        for v in t {
            for c in v.to_array() {
                bytes.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        bytes.extend_from_slice(&[0u8; 2]);
    }
    bytes
}

#[test]
fn ascii_and_binary_files_give_the_same_triangles() {
    assert_eq!(
        read_stl(&file("two.stl", TWO.as_bytes())).unwrap(),
        expected()
    );
    for header in [&b"exported by a CAD tool"[..], &b"solid but binary"[..]] {
        let path = file("two_binary.stl", &binary(header, &expected()));
        assert_eq!(read_stl(&path).unwrap(), expected(), "{:?}", header);
    }
}

#[test]
fn a_truncated_binary_file_names_the_incomplete_triangle_and_its_offset() {
    let mut bytes = binary(b"cad", &expected());
    bytes.truncate(84 + 50 + 20);
    let e = read_stl(&file("cut.stl", &bytes)).unwrap_err();
    assert!(
        matches!(
            e,
            StlError::Truncated {
                announced: 2,
                triangle: 1,
                offset: 134,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("triangle 1 (from byte 134)"), "{e}");
}

#[test]
fn an_empty_file_and_a_file_without_triangles_are_refused() {
    let e = read_stl(&file("empty.stl", b"")).unwrap_err();
    assert!(matches!(e, StlError::Empty { .. }), "{e}");
    let e = read_stl(&file("none.stl", b"solid none\nendsolid none\n")).unwrap_err();
    assert!(matches!(e, StlError::Empty { .. }), "{e}");
    let e = read_stl(&file("none.stl", &binary(b"cad", &[]))).unwrap_err();
    assert!(matches!(e, StlError::Empty { .. }), "{e}");
    let e = read_stl(&file("short.stl", &[1, 2, 3, 200, 0, 7])).unwrap_err();
    assert!(matches!(e, StlError::Short { bytes: 6, .. }), "{e}");
}

#[test]
fn a_bad_ascii_vertex_names_its_triangle_and_line() {
    let bad = TWO.replace("vertex 0 1 0.5", "vertex 0 one 0.5");
    let e = read_stl(&file("bad.stl", bad.as_bytes())).unwrap_err();
    assert!(
        matches!(
            e,
            StlError::Parse {
                triangle: 1,
                line: 9,
                ..
            }
        ),
        "{e}"
    );
    let missing = read_stl(Path::new("/nonexistent/mesh.stl")).unwrap_err();
    assert!(
        matches!(missing, StlError::Read(ReadError::Cannot { .. })),
        "{missing}"
    );
}
