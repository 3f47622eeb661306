//! To-scale SVG sketches of a tank and its baffles: the front (x-z) and the plan (x-y).

use std::fmt::Write;

/// What a sketch draws (m).
#[derive(Clone, Debug, Default)]
pub struct TankSketch {
    /// inner length, height, width
    pub length: f64,
    /// inner height
    pub height: f64,
    /// inner width
    pub width: f64,
    /// liquid depth at rest
    pub fill_height: f64,
    /// mid-plane x of every baffle
    pub baffle_x: Vec<f64>,
    /// plate thickness
    pub thickness: f64,
    /// lower edge and height of the plates
    pub bottom: f64,
    /// plate height
    pub plate_height: f64,
    /// holes per row (0: solid plates)
    pub holes: usize,
    /// rows of holes
    pub hole_rows: usize,
    /// hole size along y and z, and the centre height of the lowest row
    pub hole_length: f64,
    /// hole height
    pub hole_height: f64,
    /// centre height of the lowest row
    pub hole_centre: f64,
    /// 2D: the holes are one slot per row across the whole width
    pub slot: bool,
}

/// The sketch as an SVG document: the front view above the plan view, both to the same scale,
/// with the title and the dimensions in mm under it.
pub fn svg(s: &TankSketch, title: &str) -> String {
    let px = 560.0 / s.length.max(1e-9);
    let (w, m) = (560.0 + 40.0, 20.0);
    let front_h = s.height * px;
    let plan_h = s.width * px;
    let total_h = 30.0 + front_h + 30.0 + plan_h + 40.0;
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{total_h:.0}" viewBox="0 0 {w:.0} {total_h:.0}">"#
    );
    let _ = writeln!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        o,
        r#"<text x="{m}" y="18" font-family="sans-serif" font-size="13">{}</text>"#,
        escape(title)
    );
    // front view: z up, origin at the floor
    let y0 = 30.0 + front_h;
    let fx = |x: f64| m + x * px;
    let fz = |z: f64| y0 - z * px;
    let _ = writeln!(
        o,
        r##"<rect x="{m}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#d8ecfa" stroke="none"/>"##,
        fz(s.fill_height),
        s.length * px,
        s.fill_height * px
    );
    let _ = writeln!(
        o,
        r#"<rect x="{m}" y="30" width="{:.1}" height="{front_h:.1}" fill="none" stroke="black" stroke-width="1.5"/>"#,
        s.length * px
    );
    let rows: Vec<f64> = (0..s.hole_rows.max(1))
        .map(|r| s.hole_centre + 2.0 * r as f64 * s.hole_height)
        .collect();
    for &xb in &s.baffle_x {
        let x0 = fx(xb - 0.5 * s.thickness);
        let tw = (s.thickness * px).max(1.5);
        let _ = writeln!(
            o,
            r##"<rect x="{x0:.1}" y="{:.1}" width="{tw:.1}" height="{:.1}" fill="#333"/>"##,
            fz(s.bottom + s.plate_height),
            s.plate_height * px
        );
        if s.holes > 0 {
            for &zc in &rows {
                let _ = writeln!(
                    o,
                    r##"<rect x="{x0:.1}" y="{:.1}" width="{tw:.1}" height="{:.1}" fill="#d8ecfa"/>"##,
                    fz(zc + 0.5 * s.hole_height),
                    (s.hole_height * px).max(1.0)
                );
            }
        }
    }
    let p0 = y0 + 30.0;
    plan_view(&mut o, s, p0, px, m);
    let holes = if s.holes == 0 {
        "solid".to_string()
    } else if s.slot {
        format!(
            "{} row(s) of one {:.1} mm slot (2D)",
            s.hole_rows,
            1e3 * s.hole_height
        )
    } else {
        format!(
            "{} row(s) of {} holes {:.1} x {:.1} mm, lowest at z = {:.1} mm",
            s.hole_rows,
            s.holes,
            1e3 * s.hole_length,
            1e3 * s.hole_height,
            1e3 * s.hole_centre
        )
    };
    let _ = writeln!(
        o,
        r#"<text x="{m}" y="{:.1}" font-family="sans-serif" font-size="11">front (x-z) and plan (x-y) to scale; tank {:.0} x {:.0} x {:.0} mm; {} plate(s) {:.1} mm thick, z = {:.1} to {:.1} mm; {}</text>"#,
        p0 + plan_h + 20.0,
        1e3 * s.length,
        1e3 * s.height,
        1e3 * s.width,
        s.baffle_x.len(),
        1e3 * s.thickness,
        1e3 * s.bottom,
        1e3 * (s.bottom + s.plate_height),
        escape(&holes)
    );
    let _ = writeln!(o, "</svg>");
    o
}

/// The plan view (y down the page from `p0`): the tank outline, the plates across the width and
/// where their holes open.
fn plan_view(o: &mut String, s: &TankSketch, p0: f64, px: f64, m: f64) {
    let plan_h = s.width * px;
    let fx = |x: f64| m + x * px;
    let _ = writeln!(
        o,
        r#"<rect x="{m}" y="{p0:.1}" width="{:.1}" height="{plan_h:.1}" fill="none" stroke="black" stroke-width="1.5"/>"#,
        s.length * px
    );
    for &xb in &s.baffle_x {
        let x0 = fx(xb - 0.5 * s.thickness);
        let tw = (s.thickness * px).max(1.5);
        let _ = writeln!(
            o,
            r##"<rect x="{x0:.1}" y="{p0:.1}" width="{tw:.1}" height="{plan_h:.1}" fill="#333"/>"##
        );
        if s.holes > 0 {
            // the holes' spans across the width (a slot in 2D spans all of it)
            let spans: Vec<(f64, f64)> = if s.slot {
                vec![(0.0, s.width)]
            } else {
                (0..s.holes)
                    .map(|k| {
                        let yc = (k as f64 + 0.5) * s.width / s.holes as f64;
                        (yc - 0.5 * s.hole_length, yc + 0.5 * s.hole_length)
                    })
                    .collect()
            };
            for (a, b) in spans {
                let _ = writeln!(
                    o,
                    r##"<rect x="{x0:.1}" y="{:.1}" width="{tw:.1}" height="{:.1}" fill="#7fb8e0"/>"##,
                    p0 + a * px,
                    (b - a) * px
                );
            }
        }
    }
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sketch draws one plate per baffle in each view and one hole mark per hole and row.
    #[test]
    fn sketch_draws_every_plate_and_hole() {
        let s = TankSketch {
            length: 0.37,
            height: 0.14,
            width: 0.30,
            fill_height: 0.035,
            baffle_x: vec![0.1, 0.2, 0.3],
            thickness: 0.01,
            bottom: 0.0,
            plate_height: 0.05,
            holes: 2,
            hole_rows: 2,
            hole_length: 0.05,
            hole_height: 0.01,
            hole_centre: 0.015,
            slot: false,
        };
        let svg = svg(&s, "t");
        assert_eq!(svg.matches(r##"fill="#333""##).count(), 6);
        // front view: 2 rows per plate; plan view: 2 holes per plate
        assert_eq!(svg.matches(r##"fill="#d8ecfa"/>"##).count(), 6);
        assert_eq!(svg.matches(r##"fill="#7fb8e0""##).count(), 6);
    }
}
