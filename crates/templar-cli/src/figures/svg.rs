//! A small SVG document builder: enough for the paper's figures, nothing more.
//!
//! Coordinates given to the builder are in *picture* units (y down, as SVG has it); the figure
//! modules map world coordinates (y North) through [`Frame`].

use std::fmt::Write as _;

/// The font family every figure asks for; `png` registers exactly this family from embedded
/// bytes, so the PNG looks the same on every machine.
pub const FONT_FAMILY: &str = "DejaVu Sans";

/// Escapes text for use in SVG character data and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

/// How a shape is painted.
#[derive(Debug, Clone, PartialEq)]
pub struct Style {
    /// Fill colour (`none` for no fill).
    pub fill: String,
    /// Stroke colour (`none` for no stroke).
    pub stroke: String,
    /// Stroke width in picture units.
    pub stroke_width: f32,
    /// Opacity of the fill, in [0, 1].
    pub fill_opacity: f32,
    /// Dash pattern (`None` = solid).
    pub dash: Option<String>,
}

impl Style {
    /// A filled shape without outline.
    pub fn fill(colour: &str) -> Self {
        Self {
            fill: colour.to_owned(),
            stroke: "none".to_owned(),
            stroke_width: 0.0,
            fill_opacity: 1.0,
            dash: None,
        }
    }

    /// An outline without fill.
    pub fn stroke(colour: &str, width: f32) -> Self {
        Self {
            fill: "none".to_owned(),
            stroke: colour.to_owned(),
            stroke_width: width,
            fill_opacity: 1.0,
            dash: None,
        }
    }

    /// Adds an outline to this style.
    pub fn with_stroke(mut self, colour: &str, width: f32) -> Self {
        self.stroke = colour.to_owned();
        self.stroke_width = width;
        self
    }

    /// Sets the fill opacity.
    pub fn with_fill_opacity(mut self, opacity: f32) -> Self {
        self.fill_opacity = opacity;
        self
    }

    /// Sets a dash pattern such as `"4 3"`.
    pub fn with_dash(mut self, dash: &str) -> Self {
        self.dash = Some(dash.to_owned());
        self
    }

    fn attributes(&self) -> String {
        let mut s = format!(
            r#"fill="{}" stroke="{}""#,
            escape(&self.fill),
            escape(&self.stroke)
        );
        if self.stroke != "none" {
            let _ = write!(
                s,
                r#" stroke-width="{}" stroke-linejoin="round" stroke-linecap="round""#,
                num(self.stroke_width)
            );
        }
        if self.fill_opacity < 1.0 {
            let _ = write!(s, r#" fill-opacity="{}""#, num(self.fill_opacity));
        }
        if let Some(dash) = &self.dash {
            let _ = write!(s, r#" stroke-dasharray="{}""#, escape(dash));
        }
        s
    }
}

/// Horizontal anchoring of a text label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The label starts at the point.
    Start,
    /// The label is centred on the point.
    Middle,
    /// The label ends at the point.
    End,
}

impl Anchor {
    fn name(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

/// Formats a coordinate compactly: two decimals, no trailing zeros, never `NaN` in the file.
fn num(x: f32) -> String {
    if !x.is_finite() {
        return "0".to_owned();
    }
    let s = format!("{x:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}

fn points(pts: &[(f32, f32)]) -> String {
    let mut s = String::new();
    for (i, (x, y)) in pts.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        let _ = write!(s, "{},{}", num(*x), num(*y));
    }
    s
}

/// An SVG document under construction.
#[derive(Debug, Clone)]
pub struct Svg {
    width: f32,
    height: f32,
    body: String,
}

impl Svg {
    /// An empty document of `width` x `height` picture units with a white background.
    pub fn new(width: f32, height: f32) -> Self {
        let mut svg = Self {
            width,
            height,
            body: String::new(),
        };
        svg.rect(0.0, 0.0, width, height, &Style::fill("white"));
        svg
    }

    /// Width in picture units.
    pub fn width(&self) -> f32 {
        self.width
    }

    /// Height in picture units.
    pub fn height(&self) -> f32 {
        self.height
    }

    /// An axis-aligned rectangle.
    pub fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, style: &Style) -> &mut Self {
        let _ = writeln!(
            self.body,
            r#"<rect x="{}" y="{}" width="{}" height="{}" {}/>"#,
            num(x),
            num(y),
            num(w),
            num(h),
            style.attributes()
        );
        self
    }

    /// Whatever `draw` adds, as one link to `href` with the tooltip `title`.
    pub fn link(&mut self, href: &str, title: &str, draw: impl FnOnce(&mut Self)) -> &mut Self {
        let _ = writeln!(
            self.body,
            r#"<a href="{}"><title>{}</title>"#,
            escape(href),
            escape(title)
        );
        draw(self);
        self.body.push_str("</a>\n");
        self
    }

    /// A circle.
    pub fn circle(&mut self, cx: f32, cy: f32, r: f32, style: &Style) -> &mut Self {
        let _ = writeln!(
            self.body,
            r#"<circle cx="{}" cy="{}" r="{}" {}/>"#,
            num(cx),
            num(cy),
            num(r),
            style.attributes()
        );
        self
    }

    /// A closed polygon.
    pub fn polygon(&mut self, pts: &[(f32, f32)], style: &Style) -> &mut Self {
        let _ = writeln!(
            self.body,
            r#"<polygon points="{}" {}/>"#,
            points(pts),
            style.attributes()
        );
        self
    }

    /// An open polyline; nothing is drawn for fewer than two points.
    pub fn polyline(&mut self, pts: &[(f32, f32)], style: &Style) -> &mut Self {
        if pts.len() >= 2 {
            let _ = writeln!(
                self.body,
                r#"<polyline points="{}" {}/>"#,
                points(pts),
                style.attributes()
            );
        }
        self
    }

    /// A straight segment.
    pub fn line(&mut self, a: (f32, f32), b: (f32, f32), style: &Style) -> &mut Self {
        let _ = writeln!(
            self.body,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {}/>"#,
            num(a.0),
            num(a.1),
            num(b.0),
            num(b.1),
            style.attributes()
        );
        self
    }

    /// A text label with its baseline at `y`.
    pub fn text(
        &mut self,
        x: f32,
        y: f32,
        size: f32,
        anchor: Anchor,
        colour: &str,
        text: &str,
    ) -> &mut Self {
        let _ = writeln!(
            self.body,
            r#"<text x="{}" y="{}" font-family="{FONT_FAMILY}" font-size="{}" text-anchor="{}" fill="{}">{}</text>"#,
            num(x),
            num(y),
            num(size),
            anchor.name(),
            escape(colour),
            escape(text)
        );
        self
    }

    /// The finished document.
    pub fn finish(&self) -> String {
        format!(
            concat!(
                r#"<?xml version="1.0" encoding="UTF-8"?>"#,
                "\n",
                r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#,
                "\n{body}</svg>\n"
            ),
            w = num(self.width),
            h = num(self.height),
            body = self.body
        )
    }
}

/// Maps world coordinates (x East, y North) into a picture box with a margin, keeping the
/// aspect ratio, so that a world of any size fills the same picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    scale: f32,
    offset_x: f32,
    offset_y: f32,
    min_x: f32,
    max_y: f32,
}

impl Frame {
    /// Fits the world bounding box `(min_x, min_y)..(max_x, max_y)` into the picture rectangle
    /// starting at `(left, top)` of size `width` x `height`, centred.
    pub fn fit(
        world_min: (f32, f32),
        world_max: (f32, f32),
        left: f32,
        top: f32,
        width: f32,
        height: f32,
    ) -> Self {
        let span_x = (world_max.0 - world_min.0).max(1e-6);
        let span_y = (world_max.1 - world_min.1).max(1e-6);
        let scale = (width / span_x).min(height / span_y);
        let offset_x = left + (width - span_x * scale) / 2.0;
        let offset_y = top + (height - span_y * scale) / 2.0;
        Self {
            scale,
            offset_x,
            offset_y,
            min_x: world_min.0,
            max_y: world_max.1,
        }
    }

    /// The picture point of a world point.
    pub fn point(&self, x: f32, y: f32) -> (f32, f32) {
        (
            self.offset_x + (x - self.min_x) * self.scale,
            self.offset_y + (self.max_y - y) * self.scale,
        )
    }

    /// A world length in picture units.
    pub fn length(&self, l: f32) -> f32 {
        l * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_replaces_markup_characters() {
        assert_eq!(escape(r#"a<b & "c">"#), "a&lt;b &amp; &quot;c&quot;&gt;");
    }

    #[test]
    fn numbers_are_compact_and_never_nan() {
        assert_eq!(num(1.0), "1");
        assert_eq!(num(1.25), "1.25");
        assert_eq!(num(-0.001), "0");
        assert_eq!(num(f32::NAN), "0");
    }

    #[test]
    fn document_has_header_and_shapes() {
        let mut svg = Svg::new(100.0, 50.0);
        svg.polygon(&[(0.0, 0.0), (10.0, 0.0), (5.0, 5.0)], &Style::fill("red"));
        svg.text(1.0, 2.0, 10.0, Anchor::Start, "black", "x < y");
        let doc = svg.finish();
        assert!(doc.starts_with("<?xml"));
        assert!(doc.contains(r#"<polygon points="0,0 10,0 5,5""#));
        assert!(doc.contains("x &lt; y"));
        assert!(doc.trim_end().ends_with("</svg>"));
    }

    #[test]
    fn polyline_with_one_point_draws_nothing() {
        let mut svg = Svg::new(10.0, 10.0);
        let before = svg.finish();
        svg.polyline(&[(1.0, 1.0)], &Style::stroke("black", 1.0));
        assert_eq!(svg.finish(), before);
    }

    #[test]
    fn frame_flips_y_and_keeps_aspect() {
        // A 2 x 1 world into a 100 x 100 box: scale 50, centred vertically.
        let frame = Frame::fit((0.0, 0.0), (2.0, 1.0), 0.0, 0.0, 100.0, 100.0);
        assert_eq!(frame.point(0.0, 1.0), (0.0, 25.0));
        assert_eq!(frame.point(2.0, 0.0), (100.0, 75.0));
        assert_eq!(frame.length(1.0), 50.0);
    }
}
