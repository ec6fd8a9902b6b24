//! Drawing on top of plotters with full precision. plotters' SVG backend rounds every
//! coordinate to whole pixels, which turns smooth curves into staircases; so plotters
//! draws the frame (axes, ticks, titles, captions) and this layer draws the data (series,
//! markers, heat cells), the legend and the annotations, at sub-pixel precision. It also
//! places the legend and the labels where they cover no data, no other label and stay
//! on the canvas, judging text by the same estimate the tests use ([`text_box`]).

use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::ops::Range;

/// An axis-aligned box in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Left.
    pub x0: f64,
    /// Top.
    pub y0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y1: f64,
}

impl Rect {
    /// Whether the boxes overlap.
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// Whether `p` lies inside.
    pub fn contains(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }

    /// Whether `inner` lies wholly inside.
    pub fn encloses(&self, inner: &Rect) -> bool {
        inner.x0 >= self.x0 && inner.x1 <= self.x1 && inner.y0 >= self.y0 && inner.y1 <= self.y1
    }

    /// Whether the segment a–b passes through the box.
    pub fn hits_segment(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        if self.contains(a) || self.contains(b) {
            return true;
        }
        // Liang–Barsky clipping: the segment meets the box iff some t ∈ [0, 1] is inside.
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-dx, a.0 - self.x0),
            (dx, self.x1 - a.0),
            (-dy, a.1 - self.y0),
            (dy, self.y1 - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return false;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }

    /// The square of half-width `r` about `p`.
    pub fn around(p: (f64, f64), r: f64) -> Rect {
        Rect {
            x0: p.0 - r,
            y0: p.1 - r,
            x1: p.0 + r,
            y1: p.1 + r,
        }
    }

    /// The box grown by `d` on every side.
    pub fn grown(&self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }
}

/// Horizontal alignment of a text at its x.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// x is the left end.
    Start,
    /// x is the centre.
    Middle,
    /// x is the right end.
    End,
}

/// The estimated extent of a text of `chars` characters at font size `size` whose
/// baseline is at `y`: 0.6 em per character, 0.8 em above the baseline and 0.25 em
/// below. A generous estimate for a sans-serif font, shared with the tests.
pub fn text_box(x: f64, y: f64, size: f64, chars: usize, anchor: Anchor) -> Rect {
    let w = 0.6 * size * chars as f64;
    let x0 = match anchor {
        Anchor::Start => x,
        Anchor::Middle => x - 0.5 * w,
        Anchor::End => x - w,
    };
    Rect {
        x0,
        y0: y - 0.8 * size,
        x1: x0 + w,
        y1: y + 0.25 * size,
    }
}

/// One axis of a plotting area: data range (log or linear) onto pixels.
#[derive(Debug, Clone, Copy)]
struct AxisMap {
    lo: f64,
    hi: f64,
    log: bool,
    p0: f64,
    p1: f64,
}

impl AxisMap {
    fn map(&self, v: f64) -> f64 {
        let t = if self.log {
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        self.p0 + (self.p1 - self.p0) * t
    }
}

/// The data-to-pixel map of a plotting area, as plotters maps it but without rounding.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    x: AxisMap,
    y: AxisMap,
    /// The plotting area in pixels.
    pub area: Rect,
}

impl Frame {
    /// The frame of a plotting area with pixel range `pixels` (plotters'
    /// `plotting_area().get_pixel_range()`) showing x over `x` and y over `y` (lo, hi,
    /// logarithmic).
    pub fn new(
        pixels: (Range<i32>, Range<i32>),
        x: (f64, f64, bool),
        y: (f64, f64, bool),
    ) -> Frame {
        let (xr, yr) = pixels;
        // plotters maps onto [start, end − 1], y upwards.
        let (left, right) = (xr.start as f64, (xr.end - 1) as f64);
        let (top, bottom) = (yr.start as f64, (yr.end - 1) as f64);
        Frame {
            x: AxisMap {
                lo: x.0,
                hi: x.1,
                log: x.2,
                p0: left,
                p1: right,
            },
            y: AxisMap {
                lo: y.0,
                hi: y.1,
                log: y.2,
                p0: bottom,
                p1: top,
            },
            area: Rect {
                x0: left,
                y0: top,
                x1: right,
                y1: bottom,
            },
        }
    }

    /// A data point in pixels.
    pub fn px(&self, p: (f64, f64)) -> (f64, f64) {
        (self.x.map(p.0), self.y.map(p.1))
    }
}

/// An SVG colour.
fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Text safe inside an SVG element.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A pixel coordinate with sub-pixel precision.
fn coord(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// The elements drawn over a plotters chart, and what they occupy (for placing labels).
pub struct Overlay {
    svg: String,
    /// Segments of the data series, in pixels.
    segments: Vec<((f64, f64), (f64, f64))>,
    /// Boxes taken: markers, the legend, labels.
    taken: Vec<Rect>,
    /// The canvas.
    canvas: Rect,
}

/// A legend entry: a label and its series' colour.
pub type LegendEntry = (String, RGBColor);

impl Overlay {
    /// An overlay for a canvas of `size` pixels.
    pub fn new(size: (u32, u32)) -> Overlay {
        Overlay {
            svg: String::new(),
            segments: Vec::new(),
            taken: Vec::new(),
            canvas: Rect {
                x0: 0.0,
                y0: 0.0,
                x1: size.0 as f64,
                y1: size.1 as f64,
            },
        }
    }

    /// A data series through `points` (pixels), 2 px wide.
    pub fn series(&mut self, points: &[(f64, f64)], colour: RGBColor) {
        self.polyline(
            points,
            &format!(
                r#"class="series" fill="none" stroke="{}" stroke-width="2" stroke-linejoin="round" stroke-linecap="round""#,
                hex(colour)
            ),
        );
    }

    /// A polyline through the finite ones of `points` with `attributes`; its segments
    /// are then data that labels keep clear of.
    fn polyline(&mut self, points: &[(f64, f64)], attributes: &str) {
        let pts: Vec<(f64, f64)> = points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if pts.len() < 2 {
            return;
        }
        self.segments.extend(pts.windows(2).map(|w| (w[0], w[1])));
        let list: Vec<String> = pts
            .iter()
            .map(|p| format!("{},{}", coord(p.0), coord(p.1)))
            .collect();
        let _ = writeln!(
            self.svg,
            r#"<polyline {attributes} points="{}"/>"#,
            list.join(" ")
        );
    }

    /// A filled rectangle (a heat cell or a colour-bar step), tagged with `class`.
    pub fn cell(&mut self, r: Rect, colour: RGBColor, class: &str) {
        let _ = writeln!(
            self.svg,
            r#"<rect class="{class}" x="{}" y="{}" width="{}" height="{}" fill="{}" stroke="none"/>"#,
            coord(r.x0),
            coord(r.y0),
            coord(r.x1 - r.x0),
            coord(r.y1 - r.y0),
            hex(colour)
        );
    }

    /// A line that is not a data series (a reference or saturation line), dashed.
    pub fn guide(&mut self, points: &[(f64, f64)], colour: RGBColor, class: &str) {
        self.polyline(
            points,
            &format!(
                r#"class="{class}" fill="none" stroke="{}" stroke-width="1.5" stroke-dasharray="6 4""#,
                hex(colour)
            ),
        );
    }

    /// The marker of a saturation kink (a filled circle of radius 6).
    pub fn kink(&mut self, p: (f64, f64)) {
        self.taken.push(Rect::around(p, 6.0));
        let _ = writeln!(
            self.svg,
            r##"<circle class="marker" cx="{}" cy="{}" r="6" fill="#000000" stroke="none"/>"##,
            coord(p.0),
            coord(p.1)
        );
    }

    /// A data point of a series (a small filled circle).
    pub fn dot(&mut self, p: (f64, f64), colour: RGBColor) {
        self.taken.push(Rect::around(p, 4.0));
        let _ = writeln!(
            self.svg,
            r#"<circle class="point" cx="{}" cy="{}" r="4" fill="{}" stroke="none"/>"#,
            coord(p.0),
            coord(p.1),
            hex(colour)
        );
    }

    /// The marker of a fold (a filled triangle).
    pub fn fold(&mut self, p: (f64, f64)) {
        let r = 7.0;
        self.taken.push(Rect::around(p, r));
        let _ = writeln!(
            self.svg,
            r##"<polygon class="marker" points="{},{} {},{} {},{}" fill="#780000" stroke="none"/>"##,
            coord(p.0),
            coord(p.1 - r),
            coord(p.0 - 0.87 * r),
            coord(p.1 + 0.5 * r),
            coord(p.0 + 0.87 * r),
            coord(p.1 + 0.5 * r)
        );
    }

    /// The marker of a validity boundary or a vanishing contact (a red cross).
    pub fn cross(&mut self, p: (f64, f64)) {
        let r = 6.0;
        self.taken.push(Rect::around(p, r));
        for (a, b) in [((-r, -r), (r, r)), ((-r, r), (r, -r))] {
            let _ = writeln!(
                self.svg,
                r##"<line class="marker" x1="{}" y1="{}" x2="{}" y2="{}" stroke="#FF0000" stroke-width="3"/>"##,
                coord(p.0 + a.0),
                coord(p.1 + a.1),
                coord(p.0 + b.0),
                coord(p.1 + b.1)
            );
        }
    }

    /// A reference marker (an open diamond): a value printed in the source.
    pub fn reference(&mut self, p: (f64, f64)) {
        let r = 6.5;
        self.taken.push(Rect::around(p, r));
        let _ = writeln!(
            self.svg,
            r##"<polygon class="reference" points="{},{} {},{} {},{} {},{}" fill="none" stroke="#D55E00" stroke-width="2"/>"##,
            coord(p.0),
            coord(p.1 - r),
            coord(p.0 + r),
            coord(p.1),
            coord(p.0),
            coord(p.1 + r),
            coord(p.0 - r),
            coord(p.1)
        );
    }

    /// Whether a box is free: on the canvas, inside `within`, over no series and no taken
    /// box.
    fn free(&self, b: &Rect, within: &Rect) -> bool {
        within.encloses(b)
            && self.canvas.encloses(b)
            && !self.taken.iter().any(|t| t.intersects(b))
            && !self.segments.iter().any(|(p, q)| b.hits_segment(*p, *q))
    }

    /// Place a label for the point `at` (pixels) inside `within`: next to it where there
    /// is room, else at the nearest free place with a thin leader line. Returns whether
    /// it found a free place (it is drawn next to the point regardless).
    pub fn label(&mut self, at: (f64, f64), text: &str, size: f64, within: &Rect) -> bool {
        self.place(at, text, size, within, true)
    }

    /// A note (no point of its own): placed as near `at` as there is room, without a
    /// leader line.
    pub fn note(&mut self, at: (f64, f64), text: &str, size: f64, within: &Rect) -> bool {
        self.place(at, text, size, within, false)
    }

    fn place(
        &mut self,
        at: (f64, f64),
        text: &str,
        size: f64,
        within: &Rect,
        leader: bool,
    ) -> bool {
        let chars = text.chars().count();
        let w = 0.6 * size * chars as f64;
        // Candidate baselines: around the point first, then ever farther away.
        let mut candidates: Vec<(f64, f64)> = vec![
            (at.0 + 10.0, at.1 - 10.0),
            (at.0 + 10.0, at.1 + 8.0 + 0.8 * size),
            (at.0 - 10.0 - w, at.1 - 10.0),
            (at.0 - 10.0 - w, at.1 + 8.0 + 0.8 * size),
            (at.0 - 0.5 * w, at.1 - 12.0),
            (at.0 - 0.5 * w, at.1 + 12.0 + 0.8 * size),
        ];
        let fits =
            |(x, y): &(f64, f64)| self.free(&text_box(*x, *y, size, chars, Anchor::Start), within);
        // Only where none of those is free: every place on a 6 px grid, nearest first.
        let found = candidates.iter().position(fits).or_else(|| {
            let step = 6.0;
            let (nx, ny) = (
                ((within.x1 - within.x0) / step) as i32,
                ((within.y1 - within.y0) / step) as i32,
            );
            let mut ring: Vec<(f64, (f64, f64))> = Vec::new();
            for i in 0..=nx {
                for j in 0..=ny {
                    let p = (within.x0 + i as f64 * step, within.y0 + j as f64 * step);
                    let centre = (p.0 + 0.5 * w - at.0, p.1 - 0.3 * size - at.1);
                    ring.push((centre.0 * centre.0 + centre.1 * centre.1, p));
                }
            }
            ring.sort_by(|a, b| a.0.total_cmp(&b.0));
            let k = ring.iter().position(|(_, p)| fits(p))?;
            candidates.push(ring[k].1);
            Some(candidates.len() - 1)
        });
        let (x, y, placed) = match found {
            Some(k) => (candidates[k].0, candidates[k].1, true),
            None => (candidates[0].0, candidates[0].1, false),
        };
        let b = text_box(x, y, size, chars, Anchor::Start);
        if leader && found.is_some_and(|k| k >= 6) {
            // Far from its point: a leader line from the point to the label's nearer edge.
            let end = (
                at.0.clamp(b.x0, b.x1),
                if at.1 < b.y0 { b.y0 } else { b.y1 },
            );
            let _ = writeln!(
                self.svg,
                r##"<line class="leader" x1="{}" y1="{}" x2="{}" y2="{}" stroke="#808080" stroke-width="1"/>"##,
                coord(at.0),
                coord(at.1),
                coord(end.0),
                coord(end.1)
            );
        }
        self.taken.push(b);
        self.text(x, y, text, size, Anchor::Start, "label");
        placed
    }

    /// A text with its baseline at `y`.
    pub fn text(&mut self, x: f64, y: f64, text: &str, size: f64, anchor: Anchor, class: &str) {
        let anchor = match anchor {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        };
        let _ = writeln!(
            self.svg,
            r##"<text class="{class}" x="{}" y="{}" font-family="sans-serif" font-size="{size}" text-anchor="{anchor}" fill="#000000">{}</text>"##,
            coord(x),
            coord(y),
            escape(text)
        );
    }

    /// The legend: a box of samples and labels, placed in a corner or along an edge of
    /// `within` where it covers no data. Returns false (and draws nothing) where there is
    /// no such place.
    pub fn legend(&mut self, entries: &[LegendEntry], size: f64, within: &Rect) -> bool {
        if entries.is_empty() {
            return true;
        }
        let chars = entries
            .iter()
            .map(|(l, _)| l.chars().count())
            .max()
            .unwrap_or(0);
        let (pad, sample, line) = (8.0, 24.0, size + 7.0);
        let w = pad + sample + 8.0 + 0.6 * size * chars as f64 + pad;
        let h = pad + line * entries.len() as f64 + pad - 6.0;
        let inset = 10.0;
        let (l, r) = (within.x0 + inset, within.x1 - inset - w);
        let (t, b) = (within.y0 + inset, within.y1 - inset - h);
        let (cx, cy) = (0.5 * (l + r), 0.5 * (t + b));
        let spots = [
            (r, t),
            (l, t),
            (r, b),
            (l, b),
            (cx, t),
            (cx, b),
            (r, cy),
            (l, cy),
        ];
        let box_at = |(x, y): (f64, f64)| Rect {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        };
        let Some(frame) = spots.into_iter().map(box_at).find(|b| self.free(b, within)) else {
            return false;
        };
        let (x, y) = (frame.x0, frame.y0);
        self.taken.push(frame);
        let _ = writeln!(
            self.svg,
            r##"<rect class="legend" x="{}" y="{}" width="{}" height="{}" fill="#FFFFFF" fill-opacity="0.9" stroke="#A0A0A0"/>"##,
            coord(x),
            coord(y),
            coord(w),
            coord(h)
        );
        for (k, (label, colour)) in entries.iter().enumerate() {
            let base = y + pad + line * k as f64 + 0.8 * size;
            let mid = base - 0.3 * size;
            let _ = writeln!(
                self.svg,
                r#"<line class="legend-sample" x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="2"/>"#,
                coord(x + pad),
                coord(mid),
                coord(x + pad + sample),
                coord(mid),
                hex(*colour)
            );
            self.text(
                x + pad + sample + 8.0,
                base,
                label,
                size,
                Anchor::Start,
                "legend-label",
            );
        }
        true
    }

    /// The SVG document `svg` with the elements on top of what plotters drew.
    pub fn finish(self, mut svg: String) -> String {
        if let Some(end) = svg.rfind("</svg>") {
            svg.insert_str(end, &self.svg);
        }
        svg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_through_boxes() {
        let b = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 10.0,
            y1: 10.0,
        };
        assert!(b.hits_segment((-5.0, 5.0), (15.0, 5.0)));
        assert!(b.hits_segment((5.0, 5.0), (50.0, 50.0)));
        assert!(!b.hits_segment((-5.0, -1.0), (15.0, -1.0)));
        assert!(!b.hits_segment((11.0, 0.0), (20.0, 10.0)));
        assert!(b.hits_segment((-1.0, 11.0), (11.0, -1.0)));
    }

    #[test]
    fn frames_map_like_plotters_without_rounding() {
        let f = Frame::new((100..501, 50..251), (0.0, 1.0, false), (1.0, 100.0, true));
        assert_eq!(f.px((0.0, 1.0)), (100.0, 250.0));
        assert_eq!(f.px((1.0, 100.0)), (500.0, 50.0));
        let (x, y) = f.px((0.3, 10.0));
        assert!((x - 220.0).abs() < 1e-9 && (y - 150.0).abs() < 1e-9);
    }
}
