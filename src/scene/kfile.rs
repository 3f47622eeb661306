//! LS-DYNA keyword (`.k`) reader for SPH models, following the rules collected in
//! `shared/kfiles/FORMAT_RULES.md`: fixed columns (never split on whitespace), comma free format,
//! long and I10 formats (`*KEYWORD LONG=Y`, per-keyword `+`, `-`, `%`), `$` comments anywhere,
//! blank fields as defaults, `_TITLE` lines, Fortran numbers (`1.00000+4`, `5.-2`, `D`
//! exponents), `*PARAMETER` with `&name` / `-&name`, nested `*INCLUDE` and `*INCLUDE_PATH`, and
//! everything after `*END` ignored. The reader never panics; errors name the file and line.
//!
//! The format has no units: [`Units`] converts to SI.

#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// Unit system of a keyword file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Units {
    /// metre, kilogram, second
    #[default]
    #[serde(rename = "m-kg-s")]
    MKgS,
    /// millimetre, millisecond, kilogram
    #[serde(rename = "mm-ms-kg")]
    MmMsKg,
    /// millimetre, second, tonne
    #[serde(rename = "mm-s-tonne")]
    MmSTonne,
}

impl Units {
    /// (length, time, mass) in m, s, kg.
    pub fn factors(self) -> (f64, f64, f64) {
        match self {
            Units::MKgS => (1.0, 1.0, 1.0),
            Units::MmMsKg => (1e-3, 1e-3, 1.0),
            Units::MmSTonne => (1e-3, 1.0, 1e3),
        }
    }
}

/// A reader error: file, line, what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct KError {
    /// the file
    pub file: String,
    /// 1-based line (0 when not tied to a line)
    pub line: usize,
    /// what is wrong and what was expected
    pub message: String,
}

/// One SPH particle (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct KParticle {
    /// node / element id
    pub nid: i64,
    /// part id
    pub pid: i64,
    /// mass (kg)
    pub mass: f64,
    /// position (m)
    pub pos: [f64; 3],
    /// initial velocity (m/s)
    pub vel: [f64; 3],
}

/// A part with its section and material settings.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct KPart {
    /// heading line
    pub heading: String,
    /// section id
    pub secid: i64,
    /// material id
    pub mid: i64,
    /// smoothing-length ratio CSLH (None: default 1.2)
    pub cslh: Option<f64>,
    /// HMIN, HMAX scale factors
    pub hmin_hmax: (f64, f64),
    /// rest density RO (kg/m^3) of the material
    pub rho: Option<f64>,
}

/// What a keyword file holds (SI units).
#[derive(Clone, Debug, Default)]
pub struct KFile {
    /// SPH particles in file order
    pub particles: Vec<KParticle>,
    /// parts by id
    pub parts: BTreeMap<i64, KPart>,
    /// symmetry planes as (point, unit normal into the body)
    pub symmetry_planes: Vec<([f64; 3], [f64; 3])>,
    /// gravity magnitude (m/s^2) acting in -z from *LOAD_BODY_Z (curve value at t = 0 times SF)
    pub gravity: Option<f64>,
    /// mesh nodes that are not SPH particles (skipped)
    pub mesh_nodes: usize,
    /// warnings, each naming the keyword and the line
    pub warnings: Vec<String>,
    /// files read (the master first)
    pub files: Vec<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Format {
    Standard,
    Long,
    I10,
}

/// A data line with its origin.
#[derive(Clone, Debug)]
struct Line {
    text: String,
    file: usize,
    line: usize,
    format: Format,
}

struct Reader {
    files: Vec<PathBuf>,
    include_paths: Vec<PathBuf>,
    master_dir: PathBuf,
    lines: Vec<Line>,
    depth: usize,
    /// the files being read, outermost first (an include of one of them is a cycle)
    stack: Vec<PathBuf>,
}

impl Reader {
    fn err(&self, file: usize, line: usize, message: impl Into<String>) -> KError {
        KError {
            file: self
                .files
                .get(file)
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            line,
            message: message.into(),
        }
    }

    fn resolve(&self, name: &str, from: &Path) -> Option<PathBuf> {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.exists().then(|| p.to_path_buf());
        }
        let mut dirs = vec![self.master_dir.clone()];
        if let Some(d) = from.parent() {
            dirs.push(d.to_path_buf());
        }
        dirs.extend(self.include_paths.iter().cloned());
        dirs.into_iter().map(|d| d.join(p)).find(|c| c.is_file())
    }

    /// Read a file's lines into self.lines, expanding includes; stops at *END.
    fn read(&mut self, path: &Path, inherited: Format, master: bool) -> Result<Format, KError> {
        let bytes = std::fs::read(path).map_err(|e| KError {
            file: path.display().to_string(),
            line: 0,
            message: format!("cannot read: {e}"),
        })?;
        if let Some(what) = not_text(&bytes) {
            return Err(KError {
                file: path.display().to_string(),
                line: 0,
                message: format!(
                    "{what}: a keyword file is plain text (ASCII or UTF-8), as LS-PrePost writes it"
                ),
            });
        }
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let fid = self.files.len();
        self.files.push(path.to_path_buf());
        self.stack
            .push(std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()));
        let mut deck_format = inherited;
        let raw: Vec<&str> = text.lines().collect();
        let mut k = 0;
        let mut block_format = deck_format;
        while k < raw.len() {
            let l = raw[k].trim_end_matches('\r');
            let lineno = k + 1;
            k += 1;
            if l.starts_with('$') {
                continue;
            }
            if let Some(rest) = l.strip_prefix('*') {
                let mut toks = rest.split_whitespace();
                let name = toks.next().unwrap_or("").to_ascii_uppercase();
                let extra: Vec<String> = toks.map(|t| t.to_ascii_uppercase()).collect();
                if name == "END" {
                    self.stack.pop();
                    return Ok(deck_format);
                }
                if name == "KEYWORD" {
                    // LONG= and I10= on the master's *KEYWORD set the deck format; an include's own
                    // *KEYWORD does not change it (LS-DYNA ignores long= there)
                    if master {
                        for t in &extra {
                            match t.as_str() {
                                "LONG=Y" => deck_format = Format::Long,
                                "LONG=S" => deck_format = Format::Standard,
                                "I10=Y" => deck_format = Format::I10,
                                _ => {}
                            }
                        }
                    }
                    block_format = deck_format;
                    continue;
                }
                block_format = match extra.last().map(String::as_str) {
                    Some("+") => Format::Long,
                    Some("-") => Format::Standard,
                    Some("%") => Format::I10,
                    _ => deck_format,
                };
                if name.starts_with("INCLUDE_PATH") {
                    self.include_path_lines(&raw, &mut k, path);
                    continue;
                }
                if name == "INCLUDE" {
                    self.include(&raw, &mut k, (fid, lineno), path, block_format)?;
                    continue;
                }
            }
            self.lines.push(Line {
                text: l.to_string(),
                file: fid,
                line: lineno,
                format: block_format,
            });
        }
        self.stack.pop();
        Ok(deck_format)
    }

    /// *INCLUDE_PATH: the following lines (up to the next keyword) are directories.
    fn include_path_lines(&mut self, raw: &[&str], k: &mut usize, path: &Path) {
        // following lines are directories
        while *k < raw.len() && !raw[*k].starts_with('*') {
            let d = raw[*k].trim();
            *k += 1;
            if d.is_empty() || d.starts_with('$') {
                continue;
            }
            let base = path.parent().unwrap_or(Path::new("."));
            self.include_paths.push(if Path::new(d).is_absolute() {
                PathBuf::from(d)
            } else {
                base.join(d)
            });
        }
    }

    /// *INCLUDE: the file name on the next line (continued with a trailing " +" on up to 3
    /// lines), read in place with the block's format.
    fn include(
        &mut self,
        raw: &[&str],
        k: &mut usize,
        (fid, lineno): (usize, usize),
        path: &Path,
        block_format: Format,
    ) -> Result<(), KError> {
        // the file name, continued with a trailing " +" on up to 3 lines
        let mut fname = String::new();
        let mut n = 0;
        let mut name_line = lineno;
        while *k < raw.len() {
            let d = raw[*k].trim_end_matches('\r');
            *k += 1;
            if d.starts_with('$') {
                continue;
            }
            if d.starts_with('*') {
                *k -= 1;
                break;
            }
            name_line = *k;
            n += 1;
            if let Some(s) = d.strip_suffix(" +") {
                fname.push_str(s.trim_start());
                if n < 3 {
                    continue;
                }
            } else {
                fname.push_str(d.trim());
            }
            break;
        }
        let fname = fname.trim().to_string();
        if fname.is_empty() {
            return Err(self.err(fid, lineno, "*INCLUDE without a file name on the next line"));
        }
        let Some(p) = self.resolve(&fname, path) else {
            let mut dirs = vec![self.master_dir.display().to_string()];
            dirs.extend(self.include_paths.iter().map(|d| d.display().to_string()));
            return Err(self.err(
                    fid,
                    name_line,
                    format!("*INCLUDE {fname}: file not found in {} (add the directory with *INCLUDE_PATH or include_paths)", dirs.join(", ")),
                ));
        };
        let canon = std::fs::canonicalize(&p).unwrap_or_else(|_| p.clone());
        if let Some(k) = self.stack.iter().position(|f| *f == canon) {
            let chain: Vec<String> = self.stack[k..]
                .iter()
                .chain(std::iter::once(&canon))
                .map(|f| f.display().to_string())
                .collect();
            return Err(self.err(
                fid,
                name_line,
                format!(
                    "*INCLUDE {fname}: an include cycle ({})",
                    chain.join(" -> ")
                ),
            ));
        }
        if self.depth >= 20 {
            return Err(self.err(
                fid,
                name_line,
                format!("*INCLUDE {fname}: includes nested more than 20 deep"),
            ));
        }
        self.depth += 1;
        self.read(&p, block_format, false)?;
        self.depth -= 1;
        Ok(())
    }
}

/// Why bytes are not a text keyword file: a UTF-16 byte-order mark or NUL bytes (UTF-16
/// without a mark, or binary data).
fn not_text(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(&[0xFF, 0xFE]) || bytes.starts_with(&[0xFE, 0xFF]) {
        return Some("UTF-16 text (byte-order mark)");
    }
    if bytes.iter().take(1 << 20).any(|&b| b == 0) {
        return Some("binary data or UTF-16 text (NUL bytes)");
    }
    None
}

/// Field widths of a card in standard format; long and I10 formats are derived from them.
fn widths(base: &[usize], f: Format) -> Vec<usize> {
    base.iter()
        .map(|&w| match f {
            Format::Standard => w,
            Format::Long => w.max(20),
            Format::I10 => w.max(10),
        })
        .collect()
}

/// Split a data line into fields: comma free format, else fixed columns. None = blank.
fn split(line: &Line, base: &[usize]) -> Result<Vec<Option<String>>, String> {
    let t = &line.text;
    if t.contains(',') {
        return Ok(t
            .split(',')
            .map(|s| {
                let s = s.trim();
                (!s.is_empty()).then(|| s.to_string())
            })
            .collect());
    }
    if t.contains('\t') {
        return Err("a TAB in a fixed-format data line: fields are read by column, so replace tabs by spaces".into());
    }
    let chars: Vec<char> = t.chars().collect();
    let mut out = Vec::new();
    let mut pos = 0;
    for w in widths(base, line.format) {
        let end = (pos + w).min(chars.len());
        let s: String = if pos < chars.len() {
            chars[pos..end].iter().collect()
        } else {
            String::new()
        };
        let s = s.trim().to_string();
        out.push((!s.is_empty()).then_some(s));
        pos += w;
    }
    // LS-PrePost writes the last field of some cards wider than the manual (NEND in 33-42):
    // keep a trailing token beyond the last column as part of the last field
    if pos < chars.len() {
        let tail: String = chars[pos..].iter().collect();
        let tail = tail.trim();
        if !tail.is_empty() {
            if let Some(last) = out.last_mut() {
                let joined = format!("{}{}", last.clone().unwrap_or_default(), tail);
                *last = Some(joined.trim().to_string());
            }
        }
    }
    Ok(out)
}

/// Parse a real: Fortran exponents (`1.25-4`, `5.-2`, `1.0D+4`) and `&name` / `-&name`.
fn real(s: &str, params: &HashMap<String, f64>) -> Result<f64, String> {
    let s = s.trim();
    if let Some(name) = s.strip_prefix("-&") {
        return params
            .get(name)
            .map(|v| -v)
            .ok_or_else(|| format!("unknown parameter &{name}"));
    }
    if let Some(name) = s.strip_prefix('&') {
        return params
            .get(name)
            .copied()
            .ok_or_else(|| format!("unknown parameter &{name}"));
    }
    let mut t: String = s.replace(['D', 'd'], "e");
    if t.parse::<f64>().is_err() {
        // a sign after the mantissa without an E is an exponent
        let b = t.as_bytes();
        if let Some(i) = (1..b.len())
            .rev()
            .find(|&i| (b[i] == b'+' || b[i] == b'-') && !matches!(b[i - 1], b'e' | b'E'))
        {
            t.insert(i, 'e');
        }
    }
    let v: f64 = t.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("'{s}' is not a finite number"))
    }
}

/// Field j of a split card as a real: None when blank or absent.
fn opt_real(
    f: &[Option<String>],
    j: usize,
    params: &HashMap<String, f64>,
) -> Result<Option<f64>, String> {
    f.get(j)
        .and_then(|x| x.as_deref())
        .map(|s| real(s, params))
        .transpose()
}

/// Field j of a split card as an integer: None when blank or absent.
fn opt_int(
    f: &[Option<String>],
    j: usize,
    params: &HashMap<String, f64>,
) -> Result<Option<i64>, String> {
    f.get(j)
        .and_then(|x| x.as_deref())
        .map(|s| int(s, params))
        .transpose()
}

fn int(s: &str, params: &HashMap<String, f64>) -> Result<i64, String> {
    let v = real(s, params)?;
    if v.fract() != 0.0 || v.abs() > 9.0e18 {
        return Err(format!("'{s}' is not an integer"));
    }
    Ok(v as i64)
}

/// Read a keyword file with extra include directories, converting to SI with `units`.
pub fn read(path: &Path, units: Units, include_paths: &[PathBuf]) -> Result<KFile, KError> {
    let mut r = Reader {
        files: Vec::new(),
        include_paths: include_paths.to_vec(),
        master_dir: path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from(".")),
        lines: Vec::new(),
        depth: 0,
        stack: Vec::new(),
    };
    r.read(path, Format::Standard, true)?;
    parse(r, units)
}

/// The largest coordinate a node may have (m): beyond it a value is a units or column error.
const MAX_COORDINATE: f64 = 1.0e9;

struct Elem {
    nid: i64,
    pid: i64,
    mass: f64,
    is_volume: bool,
    line: (usize, usize),
}

/// (file, line) of a line, for messages.
fn loc(l: &Line) -> (usize, usize) {
    (l.file, l.line)
}

/// A keyword and its data lines.
struct Block<'a> {
    r: &'a Reader,
    /// the keyword as written, upper case (`SECTION_SPH_TITLE`)
    name: String,
    /// the keyword without `_TITLE`
    base_name: String,
    /// whether the keyword has a title line first
    title: bool,
    /// the keyword line
    kl: &'a Line,
    /// every line of the block
    block: Vec<&'a Line>,
    /// the non-blank lines of the block
    data: Vec<&'a Line>,
}

impl Block<'_> {
    fn e(&self, l: &Line, m: String) -> KError {
        self.r.err(l.file, l.line, format!("*{}: {m}", self.name))
    }

    fn fields(&self, l: &Line, w: &[usize]) -> Result<Vec<Option<String>>, KError> {
        split(l, w).map_err(|m| self.e(l, m))
    }
}

/// What the keywords of a deck have given so far, before particles are joined with their nodes,
/// parts, sections and materials.
#[derive(Default)]
struct Parser {
    /// length, time and mass factors to SI
    lf: f64,
    tf: f64,
    mf: f64,
    out: KFile,
    params: HashMap<String, f64>,
    nodes: HashMap<i64, [f64; 3]>,
    elems: Vec<Elem>,
    /// node id -> (file, line) of its *ELEMENT_SPH
    elem_seen: HashMap<i64, (usize, usize)>,
    /// section id -> (CSLH, HMIN, HMAX)
    sections: HashMap<i64, (Option<f64>, f64, f64)>,
    /// material id -> density (kg/m^3)
    mats: HashMap<i64, f64>,
    node_vel: Vec<(i64, [f64; 3])>,
    box_vel: Vec<(i64, [f64; 3], (usize, usize))>,
    boxes: HashMap<i64, [f64; 6]>,
    /// curve id -> value at its first abscissa
    curves: HashMap<i64, f64>,
    load_z: Option<(i64, f64, (usize, usize))>,
    /// messages given once
    warned: HashMap<String, ()>,
    mesh_gen: bool,
}

/// Group the lines into blocks (a keyword line and its data lines) and hand each to the parser.
fn parse(r: Reader, units: Units) -> Result<KFile, KError> {
    let (lf, tf, mf) = units.factors();
    let mut p = Parser {
        lf,
        tf,
        mf,
        out: KFile {
            files: r.files.clone(),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut i = 0;
    let lines = &r.lines;
    while i < lines.len() {
        let kl = &lines[i];
        i += 1;
        let Some(rest) = kl.text.strip_prefix('*') else {
            // data before the first keyword (not after *KEYWORD, which is dropped): ignore blanks
            if !kl.text.trim().is_empty() {
                p.out.warnings.push(format!(
                    "{}:{}: data line outside any keyword ignored",
                    r.files[kl.file].display(),
                    kl.line
                ));
            }
            continue;
        };
        let name = rest
            .split_whitespace()
            .next()
            .unwrap_or("")
            .to_ascii_uppercase();
        let start = i;
        while i < lines.len() && !lines[i].text.starts_with('*') {
            i += 1;
        }
        // blank lines inside cards are skipped except where a heading line is expected
        let block: Vec<&Line> = lines[start..i].iter().collect();
        let data = block
            .iter()
            .copied()
            .filter(|l| !l.text.trim().is_empty())
            .collect();
        let b = Block {
            r: &r,
            title: name.ends_with("_TITLE"),
            base_name: name.trim_end_matches("_TITLE").to_string(),
            name,
            kl,
            block,
            data,
        };
        p.keyword(&b)?;
    }
    p.finish(&r)
}

impl Parser {
    fn keyword(&mut self, b: &Block) -> Result<(), KError> {
        match b.base_name.as_str() {
            "TITLE" => {}
            "PARAMETER" => self.parameter(b)?,
            "NODE" => self.node(b)?,
            "ELEMENT_SPH" | "ELEMENT_SPH_VOLUME" => self.element_sph(b)?,
            "PART" => self.part(b)?,
            "SECTION_SPH" => self.section_sph(b)?,
            "MAT_NULL" | "MAT_009" => self.material(b)?,
            "BOUNDARY_SPH_SYMMETRY_PLANE" => self.symmetry_plane(b)?,
            "INITIAL_VELOCITY_NODE" => self.initial_velocity_node(b)?,
            "INITIAL_VELOCITY" => self.initial_velocity(b)?,
            "DEFINE_BOX" => self.define_box(b)?,
            "LOAD_BODY_Z" => self.load_body_z(b)?,
            "DEFINE_CURVE" => self.define_curve(b)?,
            n if n.starts_with("DEFINE_SPH_MESH") => self.mesh_generator(b),
            _ => self.unused(b),
        }
        Ok(())
    }

    fn parameter(&mut self, b: &Block) -> Result<(), KError> {
        for l in &b.data {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10, 10, 10])?;
            for pair in f.chunks(2) {
                let Some(n) = pair[0].as_deref() else {
                    continue;
                };
                // the type letter is the first character (a mutated or non-ASCII
                // file may start with a multi-byte one: split on a char boundary)
                let k = n.chars().next().map_or(0, char::len_utf8);
                let (ty, nm) = n.split_at(k);
                let nm = nm.trim().to_string();
                let v = pair.get(1).cloned().flatten().unwrap_or_default();
                match ty.to_ascii_uppercase().as_str() {
                    "R" | "I" => {
                        let x = real(&v, &self.params)
                            .map_err(|m| b.e(l, format!("parameter {nm}: {m}")))?;
                        self.params.insert(nm, x);
                    }
                    "C" => {
                        self.warned
                            .entry(format!("*PARAMETER C {nm}"))
                            .or_insert_with(|| {
                                self.out.warnings.push(format!(
                                    "{}:{}: *PARAMETER {nm}: character parameters are not used",
                                    b.r.files[l.file].display(),
                                    l.line
                                ));
                            });
                    }
                    _ => {
                        return Err(b.e(
                            l,
                            format!("parameter '{n}': the name must start with its type R, I or C"),
                        ))
                    }
                }
            }
        }
        Ok(())
    }

    fn node(&mut self, b: &Block) -> Result<(), KError> {
        for l in &b.data {
            let f = b.fields(l, &[8, 16, 16, 16, 8, 8])?;
            let Some(id) = f.first().cloned().flatten() else {
                continue;
            };
            let id = int(&id, &self.params).map_err(|m| b.e(l, format!("NID: {m}")))?;
            let mut x = [0.0; 3];
            for a in 0..3 {
                if let Some(Some(s)) = f.get(1 + a) {
                    x[a] = real(s, &self.params)
                        .map_err(|m| b.e(l, format!("{}: {m}", ["X", "Y", "Z"][a])))?
                        * self.lf;
                }
            }
            if let Some(a) = (0..3).find(|&a| x[a].abs() > MAX_COORDINATE) {
                return Err(b.e(
                    l,
                    format!(
                        "node {id}: {} = {:e} m is beyond {MAX_COORDINATE:e} m: not a model coordinate (check the units and the columns)",
                        ["X", "Y", "Z"][a],
                        x[a]
                    ),
                ));
            }
            self.nodes.insert(id, x);
        }
        Ok(())
    }

    fn element_sph(&mut self, b: &Block) -> Result<(), KError> {
        let base_name = &b.base_name;
        let vol = base_name.ends_with("VOLUME");
        for l in &b.data {
            let f = b.fields(l, &[8, 8, 16, 10])?;
            let Some(id) = f.first().cloned().flatten() else {
                continue;
            };
            let nid = int(&id, &self.params).map_err(|m| b.e(l, format!("NID: {m}")))?;
            let pid = opt_int(&f, 1, &self.params)
                .map_err(|m| b.e(l, format!("PID: {m}")))?
                .unwrap_or(0);
            let mass = opt_real(&f, 2, &self.params)
                .map_err(|m| b.e(l, format!("MASS: {m}")))?
                .unwrap_or(0.0);
            let nend = opt_int(&f, 3, &self.params)
                .map_err(|m| b.e(l, format!("NEND: {m}")))?
                .unwrap_or(0);
            let last = if nend > nid { nend } else { nid };
            if last - nid > 50_000_000 {
                return Err(b.e(
                    l,
                    format!("NEND = {nend} generates more than 5e7 particles"),
                ));
            }
            for n in nid..=last {
                if let Some(&(f0, l0)) = self.elem_seen.get(&n) {
                    return Err(b.e(
                        l,
                        format!(
                            "NID {n} is an SPH particle already ({}:{l0}): two particles would sit on one node",
                            b.r.files[f0].display()
                        ),
                    ));
                }
                self.elem_seen.insert(n, loc(l));
                self.elems.push(Elem {
                    nid: n,
                    pid,
                    mass: mass.abs(),
                    is_volume: vol || mass < 0.0,
                    line: loc(l),
                });
            }
        }
        Ok(())
    }

    fn part(&mut self, b: &Block) -> Result<(), KError> {
        // heading line, then the card; repeated pairs allowed
        let mut block = b.block.clone();
        while block.last().is_some_and(|l| l.text.trim().is_empty()) {
            block.pop();
        }
        let mut k = 0;
        while k < block.len() {
            let heading = block[k].text.trim().to_string();
            let Some(card) = block.get(k + 1) else {
                return Err(b.e(
                    block[k],
                    "a *PART needs a heading line and a card (PID SECID MID ...)".into(),
                ));
            };
            let f = b.fields(card, &[10, 10, 10, 10, 10, 10, 10, 10])?;
            let g = |j: usize| -> Result<i64, KError> {
                opt_int(&f, j, &self.params)
                    .map(|v| v.unwrap_or(0))
                    .map_err(|m| b.e(card, m))
            };
            let pid = g(0)?;
            self.out.parts.insert(
                pid,
                KPart {
                    heading,
                    secid: g(1)?,
                    mid: g(2)?,
                    ..Default::default()
                },
            );
            k += 2;
        }
        Ok(())
    }

    fn section_sph(&mut self, b: &Block) -> Result<(), KError> {
        let cards: Vec<&Line> = if b.title {
            b.block.iter().skip(1).copied().collect()
        } else {
            b.data.clone()
        };
        for l in cards.iter().filter(|l| !l.text.trim().is_empty()) {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10, 10, 10])?;
            let gv = |j: usize| -> Result<Option<f64>, KError> {
                opt_real(&f, j, &self.params).map_err(|m| b.e(l, m))
            };
            let Some(secid) = gv(0)? else { continue };
            // 0 means the default for CSLH/HMIN/HMAX (Workbench writes 0 everywhere)
            let cslh = gv(1)?.filter(|&v| v != 0.0);
            let hmin = gv(2)?.filter(|&v| v != 0.0).unwrap_or(0.2);
            let hmax = gv(3)?.filter(|&v| v != 0.0).unwrap_or(2.0);
            if gv(1)? == Some(0.0) {
                self.out.warnings.push(format!(
                    "{}:{}: *SECTION_SPH {}: CSLH = 0 read as the default 1.2",
                    b.r.files[l.file].display(),
                    l.line,
                    secid
                ));
            }
            self.sections.insert(secid as i64, (cslh, hmin, hmax));
        }
        Ok(())
    }

    fn material(&mut self, b: &Block) -> Result<(), KError> {
        let cards: Vec<&Line> = if b.title {
            b.block.iter().skip(1).copied().collect()
        } else {
            b.data.clone()
        };
        if let Some(l) = cards.iter().find(|l| !l.text.trim().is_empty()) {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10, 10, 10])?;
            let mid = opt_int(&f, 0, &self.params)
                .map_err(|m| b.e(l, m))?
                .unwrap_or(0);
            let ro = opt_real(&f, 1, &self.params).map_err(|m| b.e(l, m))?;
            if let Some(ro) = ro {
                self.mats
                    .insert(mid, ro * self.mf / (self.lf * self.lf * self.lf));
            }
        }
        Ok(())
    }

    fn symmetry_plane(&mut self, b: &Block) -> Result<(), KError> {
        for l in &b.data {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10])?;
            let mut v = [0.0; 6];
            for (j, x) in v.iter_mut().enumerate() {
                if let Some(Some(s)) = f.get(j) {
                    *x = real(s, &self.params).map_err(|m| b.e(l, m))?;
                }
            }
            let n = [v[3] - v[0], v[4] - v[1], v[5] - v[2]];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if len == 0.0 {
                return Err(b.e(
                    l,
                    "the tail (VTX, VTY, VTZ) and head (VHX, VHY, VHZ) coincide: no normal".into(),
                ));
            }
            self.out.symmetry_planes.push((
                [v[0] * self.lf, v[1] * self.lf, v[2] * self.lf],
                [n[0] / len, n[1] / len, n[2] / len],
            ));
        }
        Ok(())
    }

    fn initial_velocity_node(&mut self, b: &Block) -> Result<(), KError> {
        for l in &b.data {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10, 10, 10])?;
            let Some(id) = f.first().cloned().flatten() else {
                continue;
            };
            let nid = int(&id, &self.params).map_err(|m| b.e(l, m))?;
            let mut v = [0.0; 3];
            for a in 0..3 {
                if let Some(Some(s)) = f.get(1 + a) {
                    v[a] = real(s, &self.params).map_err(|m| b.e(l, m))? * self.lf / self.tf;
                }
            }
            self.node_vel.push((nid, v));
        }
        Ok(())
    }

    fn initial_velocity(&mut self, b: &Block) -> Result<(), KError> {
        if b.data.len() < 2 {
            return Err(b.r.err(
                b.kl.file,
                b.kl.line,
                "*INITIAL_VELOCITY needs card 1 (NSID NSIDEX BOXID) and card 2 (VX VY VZ)",
            ));
        }
        let f1 = b.fields(b.data[0], &[10, 10, 10, 10, 10])?;
        let g = |j: usize| -> Result<i64, KError> {
            opt_int(&f1, j, &self.params)
                .map(|x| x.unwrap_or(0))
                .map_err(|m| b.e(b.data[0], m))
        };
        let (nsid, boxid) = (g(0)?, g(2)?);
        let f2 = b.fields(b.data[1], &[10, 10, 10, 10, 10, 10])?;
        let mut v = [0.0; 3];
        for a in 0..3 {
            if let Some(Some(s)) = f2.get(a) {
                v[a] = real(s, &self.params).map_err(|m| b.e(b.data[1], m))? * self.lf / self.tf;
            }
        }
        if nsid != 0 {
            self.out.warnings.push(format!("{}:{}: *INITIAL_VELOCITY with a node set (NSID = {nsid}) is not supported: velocity not applied", b.r.files[b.kl.file].display(), b.kl.line));
        } else {
            self.box_vel.push((boxid, v, loc(b.kl)));
        }
        Ok(())
    }

    fn define_box(&mut self, b: &Block) -> Result<(), KError> {
        let cards: Vec<&Line> = if b.title {
            b.block.iter().skip(1).copied().collect()
        } else {
            b.data.clone()
        };
        if let Some(l) = cards.iter().find(|l| !l.text.trim().is_empty()) {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10, 10])?;
            let id = opt_int(&f, 0, &self.params)
                .map_err(|m| b.e(l, m))?
                .unwrap_or(0);
            let mut corners = [0.0; 6];
            for (j, x) in corners.iter_mut().enumerate() {
                if let Some(Some(s)) = f.get(1 + j) {
                    *x = real(s, &self.params).map_err(|m| b.e(l, m))? * self.lf;
                }
            }
            self.boxes.insert(id, corners);
        }
        Ok(())
    }

    fn load_body_z(&mut self, b: &Block) -> Result<(), KError> {
        if let Some(l) = b.data.first() {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10, 10])?;
            let lcid = opt_int(&f, 0, &self.params)
                .map_err(|m| b.e(l, m))?
                .unwrap_or(0);
            let sf = opt_real(&f, 1, &self.params)
                .map_err(|m| b.e(l, m))?
                .unwrap_or(1.0);
            self.load_z = Some((lcid, sf, loc(l)));
        }
        Ok(())
    }

    fn define_curve(&mut self, b: &Block) -> Result<(), KError> {
        let cards: Vec<&Line> = if b.title {
            b.block
                .iter()
                .skip(1)
                .copied()
                .filter(|l| !l.text.trim().is_empty())
                .collect()
        } else {
            b.data.clone()
        };
        if let Some(l) = cards.first() {
            let f = b.fields(l, &[10, 10, 10, 10, 10, 10, 10, 10])?;
            let gv = |j: usize, d: f64| -> Result<f64, KError> {
                opt_real(&f, j, &self.params)
                    .map(|x| x.unwrap_or(d))
                    .map_err(|m| b.e(l, m))
            };
            let lcid = gv(0, 0.0)? as i64;
            let sfo = gv(3, 1.0)?;
            let offo = gv(5, 0.0)?;
            let sfo = if sfo == 0.0 { 1.0 } else { sfo };
            // the value at the first abscissa (gravity self.curves are constant)
            if let Some(p) = cards.get(1) {
                let pf = b.fields(p, &[20, 20])?;
                let o = opt_real(&pf, 1, &self.params)
                    .map_err(|m| b.e(p, m))?
                    .unwrap_or(0.0);
                self.curves.insert(lcid, sfo * (o + offo));
            }
        }
        Ok(())
    }

    fn mesh_generator(&mut self, b: &Block) {
        let name = &b.name;
        self.mesh_gen = true;
        self.out.warnings.push(format!(
            "{}:{}: *{name} generates SPH particles when LS-DYNA runs; this reader does not generate them",
            b.r.files[b.kl.file].display(),
            b.kl.line
        ));
    }

    fn unused(&mut self, b: &Block) {
        let name = &b.name;
        if self.warned.insert(name.clone(), ()).is_none() {
            self.out.warnings.push(format!(
                "{}:{}: *{name} is not used by this solver (listed once)",
                b.r.files[b.kl.file].display(),
                b.kl.line
            ));
        }
    }

    /// Particles from the elements, with their nodes' positions and masses from MASS or from
    /// the volume and the part's material density.
    fn join_particles(&mut self, r: &Reader) -> Result<(), KError> {
        // join particles with nodes, parts, sections and materials
        for p in self.out.parts.values_mut() {
            if let Some(&(c, hmin, hmax)) = self.sections.get(&p.secid) {
                p.cslh = c;
                p.hmin_hmax = (hmin, hmax);
            } else {
                p.hmin_hmax = (0.2, 2.0);
            }
            p.rho = self.mats.get(&p.mid).copied();
        }
        let mut missing_part = std::collections::BTreeSet::new();
        let mut is_particle = std::collections::HashSet::new();
        for el in &self.elems {
            let Some(&pos) = self.nodes.get(&el.nid) else {
                return Err(r.err(
                    el.line.0,
                    el.line.1,
                    format!("*ELEMENT_SPH {}: no *NODE with this id in the deck", el.nid),
                ));
            };
            is_particle.insert(el.nid);
            let part = self.out.parts.get(&el.pid);
            if part.is_none() {
                missing_part.insert(el.pid);
            }
            let mass = if el.is_volume {
                match part.and_then(|p| p.rho) {
                    Some(rho) => el.mass * self.lf * self.lf * self.lf * rho,
                    None => {
                        if self
                            .warned
                            .insert(format!("volume-rho-{}", el.pid), ())
                            .is_none()
                        {
                            self.out.warnings.push(format!(
                                "{}:{}: particle {} of part {} gives a volume but the part has no *MAT_NULL/*MAT_009 density: mass set to 0",
                                r.files[el.line.0].display(), el.line.1, el.nid, el.pid
                            ));
                        }
                        0.0
                    }
                }
            } else {
                el.mass * self.mf
            };
            self.out.particles.push(KParticle {
                nid: el.nid,
                pid: el.pid,
                mass,
                pos,
                vel: [0.0; 3],
            });
        }
        if !missing_part.is_empty() {
            let list: Vec<String> = missing_part.iter().take(5).map(|p| p.to_string()).collect();
            self.out.warnings.push(format!(
                "{} part id(s) used by *ELEMENT_SPH have no *PART (e.g. {}{})",
                missing_part.len(),
                list.join(", "),
                if missing_part.len() > 5 { ", ..." } else { "" }
            ));
        }
        if self.out.particles.iter().any(|p| p.mass == 0.0) {
            let n = self.out.particles.iter().filter(|p| p.mass == 0.0).count();
            self.out.warnings.push(format!(
                "{n} particle(s) have zero mass (no MASS field and no volume density)"
            ));
        }
        self.out.mesh_nodes = self
            .nodes
            .keys()
            .filter(|k| !is_particle.contains(k))
            .count();
        Ok(())
    }

    /// Initial velocities: boxes first, then nodes.
    fn apply_velocities(&mut self, r: &Reader) -> Result<(), KError> {
        let index: HashMap<i64, usize> = self
            .out
            .particles
            .iter()
            .enumerate()
            .map(|(i, p)| (p.nid, i))
            .collect();
        for (boxid, v, l) in std::mem::take(&mut self.box_vel) {
            let b = if boxid == 0 {
                None
            } else {
                Some(*self.boxes.get(&boxid).ok_or_else(|| {
                    r.err(
                        l.0,
                        l.1,
                        format!("*INITIAL_VELOCITY: BOXID {boxid} has no *DEFINE_BOX"),
                    )
                })?)
            };
            for p in self.out.particles.iter_mut() {
                let inside = b.is_none_or(|b| {
                    (0..3).all(|a| p.pos[a] >= b[2 * a] && p.pos[a] <= b[2 * a + 1])
                });
                if inside {
                    p.vel = v;
                }
            }
        }
        for (nid, v) in std::mem::take(&mut self.node_vel) {
            if let Some(&i) = index.get(&nid) {
                self.out.particles[i].vel = v;
            }
        }
        Ok(())
    }

    fn finish(mut self, r: &Reader) -> Result<KFile, KError> {
        self.join_particles(r)?;
        self.apply_velocities(r)?;
        if let Some((lcid, sf, l)) = self.load_z {
            let c = self.curves.get(&lcid).copied().ok_or_else(|| {
                r.err(
                    l.0,
                    l.1,
                    format!("*LOAD_BODY_Z: curve LCID {lcid} has no *DEFINE_CURVE"),
                )
            })?;
            self.out.gravity = Some(c * sf * self.lf / (self.tf * self.tf));
        }
        if self.out.particles.is_empty() {
            self.out.warnings.push(if self.mesh_gen {
                "the file has 0 explicit SPH particles: its particles are generated by *DEFINE_SPH_MESH_* at run time, which this reader does not do".into()
            } else {
                "the file has 0 SPH particles (no *ELEMENT_SPH)".into()
            });
        }
        Ok(self.out)
    }
}

impl KFile {
    /// A human-readable summary (`sloshing-opt kfile`).
    pub fn summary(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "files: {}",
            self.files
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            s,
            "SPH particles: {} (mesh nodes skipped: {})",
            self.particles.len(),
            self.mesh_nodes
        );
        let mut per: BTreeMap<i64, (usize, f64)> = BTreeMap::new();
        for p in &self.particles {
            let e = per.entry(p.pid).or_default();
            e.0 += 1;
            e.1 += p.mass;
        }
        let n_parts = per.len();
        for (pid, (n, m)) in per.iter().take(12) {
            let part = self.parts.get(pid);
            let _ = writeln!(
                s,
                "  part {pid}{}: {n} particles, mass {m:.6e} kg, CSLH {}, HMIN/HMAX {}, RO {}",
                part.map(|p| format!(" \"{}\"", p.heading))
                    .unwrap_or_else(|| " (no *PART)".into()),
                part.and_then(|p| p.cslh)
                    .map(|c| c.to_string())
                    .unwrap_or_else(|| "1.2 (default)".into()),
                part.map(|p| format!("{}/{}", p.hmin_hmax.0, p.hmin_hmax.1))
                    .unwrap_or_else(|| "-".into()),
                part.and_then(|p| p.rho)
                    .map(|r| format!("{r} kg/m^3"))
                    .unwrap_or_else(|| "-".into()),
            );
        }
        if n_parts > 12 {
            let _ = writeln!(s, "  ... and {} more parts", n_parts - 12);
        }
        let total: f64 = self.particles.iter().map(|p| p.mass).sum::<f64>() + 0.0;
        let _ = writeln!(s, "total mass: {total:.6e} kg");
        if !self.particles.is_empty() {
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for p in &self.particles {
                for a in 0..3 {
                    lo[a] = lo[a].min(p.pos[a]);
                    hi[a] = hi[a].max(p.pos[a]);
                }
            }
            let _ = writeln!(s, "bounding box: {lo:?} .. {hi:?} m");
        }
        for (p, n) in &self.symmetry_planes {
            let _ = writeln!(s, "symmetry plane through {p:?} m, normal {n:?}");
        }
        let moving = self.particles.iter().filter(|p| p.vel != [0.0; 3]).count();
        let _ = writeln!(s, "initial velocities: {moving} particle(s) moving");
        if let Some(v) = self.particles.iter().find(|p| p.vel != [0.0; 3]) {
            let _ = writeln!(s, "  e.g. particle {}: {:?} m/s", v.nid, v.vel);
        }
        let _ = writeln!(
            s,
            "gravity: {}",
            self.gravity
                .map(|g| format!("{g} m/s^2 along -z (*LOAD_BODY_Z)"))
                .unwrap_or_else(|| "none in the file".into())
        );
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_numbers() {
        let p = HashMap::new();
        for (s, v) in [
            ("1.00000+4", 1e4),
            ("5.-2", 0.05),
            ("1.25-4", 1.25e-4),
            ("1.0D+4", 1e4),
            ("1.25E-04", 1.25e-4),
            ("0", 0.0),
            ("-3.5", -3.5),
            ("-1.1E-17", -1.1e-17),
        ] {
            assert!((real(s, &p).unwrap() - v).abs() <= 1e-12 * v.abs(), "{s}");
        }
        assert!(real("abc", &p).is_err());
        assert!(real("1e999", &p).is_err());
    }

    #[test]
    fn glued_fixed_fields_are_sliced_by_column() {
        let l = Line {
            text: "    1569 6.000000238E-01-1.110223041E-17 0.000000000E+00       3       0".into(),
            file: 0,
            line: 1,
            format: Format::Standard,
        };
        let f = split(&l, &[8, 16, 16, 16, 8, 8]).unwrap();
        let p = HashMap::new();
        assert_eq!(real(f[1].as_deref().unwrap(), &p).unwrap(), 0.6000000238);
        assert_eq!(
            real(f[2].as_deref().unwrap(), &p).unwrap(),
            -1.110223041e-17
        );
    }
}
