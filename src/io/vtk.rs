//! VTK output for ParaView: particle frames as XML PolyData (`.vtp`) with a `.pvd` series, and
//! legacy `.vtk` files, all written with vtkio. 2D runs are written in the x-z plane (y = 0), so
//! "up" is z in both 2D and 3D.

use crate::io::atomic::write_atomic;
use crate::sph::solver::Simulation;
use std::io::Write;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, ElementType, IOBuffer, PolyDataPiece,
    Version, VertexNumbers, Vtk,
};

/// Build the VTK model of the particles selected by `keep` (by sorted index).
pub fn particles_vtk<const D: usize>(
    sim: &Simulation<D>,
    title: &str,
    keep: impl Fn(usize) -> bool,
) -> Vtk {
    let p = &sim.particles;
    let idx: Vec<usize> = (0..p.len()).filter(|&k| keep(k)).collect();
    let mut pts = Vec::with_capacity(3 * idx.len());
    let mut vel = Vec::with_capacity(3 * idx.len());
    let to3 = |v: &nalgebra::SVector<f64, D>| -> [f64; 3] {
        if D == 3 {
            [v[0], v[1], v[2]]
        } else {
            [v[0], 0.0, v[D - 1]]
        }
    };
    for &k in &idx {
        pts.extend_from_slice(&to3(&p.pos[k]));
        vel.extend_from_slice(&to3(&p.vel[k]));
    }
    let rho: Vec<f64> = idx.iter().map(|&k| p.rho[k]).collect();
    let press: Vec<f64> = idx.iter().map(|&k| sim.pressure(k)).collect();
    let group: Vec<i32> = idx.iter().map(|&k| p.group[k] as i32).collect();
    let pid: Vec<i32> = idx.iter().map(|&k| p.id[k] as i32).collect();
    let n = idx.len() as u64;
    let scalar = |name: &str, data: IOBuffer| {
        Attribute::DataArray(DataArray {
            name: name.into(),
            elem: ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            data,
        })
    };
    let point_data = vec![
        Attribute::DataArray(DataArray {
            name: "velocity".into(),
            elem: ElementType::Vectors,
            data: vel.into(),
        }),
        scalar("density", rho.into()),
        scalar("pressure", press.into()),
        scalar("id", group.into()),
        scalar("particle", pid.into()),
    ];
    Vtk {
        version: Version::new((1, 0)),
        title: title.into(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: pts.into(),
            verts: Some(VertexNumbers::XML {
                connectivity: (0..n).collect(),
                offsets: (1..=n).collect(),
            }),
            data: Attributes {
                point: point_data,
                cell: Vec::new(),
            },
            ..Default::default()
        }),
    }
}

/// Write all particles as an XML PolyData frame (`.vtp`), atomically.
pub fn write_frame<const D: usize>(sim: &Simulation<D>, path: &Path) -> std::io::Result<()> {
    let vtk = particles_vtk(sim, "sloshing-opt frame", |_| true);
    let mut buf = Vec::new();
    vtk.write_xml(&mut buf)
        .map_err(|e| std::io::Error::other(format!("{}: {e:?}", path.display())))?;
    write_atomic(path, &buf)
}

/// Remove the frames (`frame_NNNNN.vtp`) and series (`.pvd`) an earlier run left in `dir`, so a
/// new run into the same folder leaves no stale frame; other files are left alone.
pub fn clear_frames(dir: &Path) -> std::io::Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(()); // no folder: nothing to clear
    };
    for e in entries {
        let p = e?.path();
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let frame = name.starts_with("frame_") && name.ends_with(".vtp");
        if (frame || name.ends_with(".pvd")) && p.is_file() {
            std::fs::remove_file(&p)?;
        }
    }
    Ok(())
}

/// A time series of frames in one folder: `frame_NNNNN.vtp` files and, at the end, the `.pvd`
/// collection ParaView opens as one time series.
pub struct FrameSeries {
    dir: PathBuf,
    frames: Vec<(f64, String)>,
}

impl FrameSeries {
    /// A series written into `dir` (created at the first frame).
    pub fn new(dir: PathBuf) -> FrameSeries {
        FrameSeries {
            dir,
            frames: Vec::new(),
        }
    }

    /// Write the next frame; an error names the file.
    pub fn write<const D: usize>(&mut self, sim: &Simulation<D>) -> Result<(), String> {
        std::fs::create_dir_all(&self.dir).map_err(|e| format!("{}: {e}", self.dir.display()))?;
        let name = format!("frame_{:05}.vtp", self.frames.len());
        let path = self.dir.join(&name);
        write_frame(sim, &path).map_err(|e| format!("{}: {e}", path.display()))?;
        self.frames.push((sim.time, name));
        Ok(())
    }

    /// Write `<name>.pvd` listing the frames written (nothing when there are none).
    pub fn finish(&self, name: &str) -> Result<(), String> {
        if self.frames.is_empty() {
            return Ok(());
        }
        let path = self.dir.join(format!("{name}.pvd"));
        write_pvd(&path, &self.frames).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// Write a legacy `.vtk` file (binary, or ASCII if `ascii`).
pub fn write_legacy(vtk: Vtk, path: &Path, ascii: bool) -> std::io::Result<()> {
    let bytes = legacy_encode(vtk, ascii)
        .map_err(|e| std::io::Error::other(format!("{}: {e}", path.display())))?;
    write_atomic(path, &bytes)
}

/// The bytes of a legacy binary `.vtk` file (what [`write_legacy`] writes).
pub fn legacy_bytes(vtk: Vtk) -> Result<Vec<u8>, String> {
    legacy_encode(vtk, false)
}

fn legacy_encode(mut vtk: Vtk, ascii: bool) -> Result<Vec<u8>, String> {
    vtk.version = Version::new((4, 2));
    vtk.byte_order = ByteOrder::BigEndian;
    // legacy vertices: "1 i" per cell
    if let DataSet::PolyData { pieces, .. } = &mut vtk.data {
        for piece in pieces.iter_mut() {
            if let vtkio::model::Piece::Inline(p) = piece {
                if let Some(v) = p.verts.take() {
                    let (num_cells, vertices) = v.into_legacy();
                    p.verts = Some(VertexNumbers::Legacy {
                        num_cells,
                        vertices,
                    });
                }
            }
        }
    }
    let err = |e: vtkio::Error| format!("{e:?}");
    Ok(if ascii {
        let mut s = String::new();
        vtk.write_legacy_ascii(&mut s).map_err(err)?;
        s.into_bytes()
    } else {
        let mut buf = Vec::new();
        vtk.write_legacy(&mut buf).map_err(err)?;
        buf
    })
}

/// Write a ParaView `.pvd` collection of (time, file name) frames.
pub fn write_pvd(path: &Path, frames: &[(f64, String)]) -> std::io::Result<()> {
    let mut s = Vec::new();
    writeln!(s, "<?xml version=\"1.0\"?>")?;
    writeln!(
        s,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
    )?;
    writeln!(s, "  <Collection>")?;
    for (t, f) in frames {
        writeln!(
            s,
            "    <DataSet timestep=\"{t:.6}\" group=\"\" part=\"0\" file=\"{f}\"/>"
        )?;
    }
    writeln!(s, "  </Collection>")?;
    writeln!(s, "</VTKFile>")?;
    write_atomic(path, &s)
}
