//! A minimal line-plot SVG writer shared by the examples (atomic write).

use std::fmt::Write as _;

/// One series: a label, a colour and the y values (x = index).
pub struct Series<'a> {
    pub label: &'a str,
    pub colour: &'a str,
    pub values: &'a [f64],
}

/// One panel: a title, its series and optional horizontal reference lines.
pub struct Panel<'a> {
    pub title: &'a str,
    pub series: Vec<Series<'a>>,
    pub hlines: Vec<(f64, &'a str)>,
}

/// Renders panels stacked vertically and writes `path` via a temp file + rename.
pub fn write_panels(path: &str, panels: &[Panel]) -> std::io::Result<()> {
    let (w, ph) = (720.0, 260.0);
    let (ml, mr, mt, mb) = (60.0, 150.0, 30.0, 30.0);
    let mut s = String::new();
    let total_h = ph * panels.len() as f64;
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{total_h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for (k, p) in panels.iter().enumerate() {
        let y0 = k as f64 * ph;
        let n = p
            .series
            .iter()
            .map(|s| s.values.len())
            .max()
            .unwrap_or(1)
            .max(2);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for v in p
            .series
            .iter()
            .flat_map(|s| s.values.iter())
            .chain(p.hlines.iter().map(|h| &h.0))
        {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        if hi - lo < 1e-12 {
            hi = lo + 1.0;
        }
        let pad = 0.05 * (hi - lo);
        let (lo, hi) = (lo - pad, hi + pad);
        let px = |i: f64| ml + (w - ml - mr) * i / (n - 1) as f64;
        let py = |v: f64| y0 + mt + (ph - mt - mb) * (1.0 - (v - lo) / (hi - lo));
        let _ = writeln!(
            s,
            r#"<text x="{ml}" y="{}" font-weight="bold">{}</text>"#,
            y0 + 18.0,
            p.title
        );
        let _ = writeln!(
            s,
            r##"<rect x="{ml}" y="{}" width="{}" height="{}" fill="none" stroke="#888"/>"##,
            y0 + mt,
            w - ml - mr,
            ph - mt - mb
        );
        for (v, lab) in [(lo, format!("{lo:.3}")), (hi, format!("{hi:.3}"))] {
            let _ = writeln!(s, r#"<text x="4" y="{}">{lab}</text>"#, py(v) + 4.0);
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}">t = {}</text>"#,
            w - mr - 40.0,
            y0 + ph - 10.0,
            n - 1
        );
        for (v, lab) in &p.hlines {
            let _ = writeln!(
                s,
                r##"<line x1="{ml}" x2="{}" y1="{y}" y2="{y}" stroke="#aaa" stroke-dasharray="4 3"/><text x="{}" y="{}" fill="#666">{lab}</text>"##,
                w - mr,
                ml + 4.0,
                py(*v) - 3.0,
                y = py(*v)
            );
        }
        for (j, ser) in p.series.iter().enumerate() {
            let pts: Vec<String> = ser
                .values
                .iter()
                .enumerate()
                .map(|(i, v)| format!("{:.1},{:.1}", px(i as f64), py(*v)))
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline fill="none" stroke="{}" stroke-width="2" points="{}"/>"#,
                ser.colour,
                pts.join(" ")
            );
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" fill="{}">{}</text>"#,
                w - mr + 6.0,
                y0 + mt + 14.0 + 16.0 * j as f64,
                ser.colour,
                ser.label
            );
        }
    }
    s.push_str("</svg>\n");
    if let Some(dir) = std::path::Path::new(path).parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = format!("{path}.tmp");
    std::fs::write(&tmp, s)?;
    std::fs::rename(tmp, path)
}
