//! SVG -> PNG with resvg, text set in an embedded DejaVu Sans.
//!
//! System fonts are never loaded: a fresh machine (CI, a container) often has none, and then
//! resvg silently drops every label. The embedded font makes the PNG identical everywhere.

use std::sync::{Arc, OnceLock};

use anyhow::{Context, Result, anyhow};
use resvg::{tiny_skia, usvg};

use super::svg::FONT_FAMILY;

/// The font database with the embedded faces, built once per process.
fn font_database() -> Arc<usvg::fontdb::Database> {
    static DATABASE: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DATABASE
        .get_or_init(|| {
            let mut db = usvg::fontdb::Database::new();
            db.load_font_data(dejavu::sans::regular().to_vec());
            db.load_font_data(dejavu::sans::bold().to_vec());
            db.load_font_data(dejavu::sans_mono::regular().to_vec());
            // Generic families in any SVG (ours or hand-edited) resolve to the embedded faces.
            db.set_sans_serif_family(FONT_FAMILY);
            db.set_serif_family(FONT_FAMILY);
            db.set_monospace_family("DejaVu Sans Mono");
            Arc::new(db)
        })
        .clone()
}

/// Renders an SVG document to an RGBA pixmap, `scale` pixels per picture unit.
pub fn render(svg: &str, scale: f32) -> Result<tiny_skia::Pixmap> {
    let options = usvg::Options {
        font_family: FONT_FAMILY.to_owned(),
        fontdb: font_database(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).context("SVG does not parse")?;
    let size = tree.size().to_int_size().scale_by(scale).ok_or_else(|| {
        anyhow!(
            "SVG size {:?} x {scale} is not a valid picture size",
            tree.size()
        )
    })?;
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| anyhow!("cannot allocate a {size:?} picture"))?;
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap)
}

/// Renders an SVG document to PNG bytes, `scale` pixels per picture unit.
pub fn to_png(svg: &str, scale: f32) -> Result<Vec<u8>> {
    render(svg, scale)?
        .encode_png()
        .context("PNG encoding failed")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::svg::{Anchor, Svg};

    /// Counts non-white pixels in a pixel rectangle.
    fn inked(pixmap: &tiny_skia::Pixmap, x0: u32, y0: u32, x1: u32, y1: u32) -> usize {
        let mut count = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = pixmap.pixel(x, y).unwrap();
                if p.red() < 200 || p.green() < 200 || p.blue() < 200 {
                    count += 1;
                }
            }
        }
        count
    }

    #[test]
    fn text_is_drawn_without_system_fonts() {
        let mut svg = Svg::new(200.0, 60.0);
        svg.text(10.0, 40.0, 30.0, Anchor::Start, "black", "Templar");
        let pixmap = render(&svg.finish(), 1.0).unwrap();
        assert_eq!((pixmap.width(), pixmap.height()), (200, 60));
        // The label spans roughly x 10..130, y 18..42; it must leave ink there...
        let ink = inked(&pixmap, 10, 15, 150, 45);
        assert!(ink > 200, "only {ink} dark pixels where the text should be");
        // ...and nowhere far from it.
        assert_eq!(inked(&pixmap, 0, 48, 200, 60), 0);
    }

    #[test]
    fn generic_sans_serif_resolves_to_embedded_font() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="40">
            <text x="5" y="30" font-family="sans-serif" font-size="24">Hello</text></svg>"#;
        let pixmap = render(svg, 1.0).unwrap();
        assert!(inked(&pixmap, 0, 0, 120, 40) > 100);
    }

    #[test]
    fn png_bytes_have_the_signature_and_scale() {
        let png = to_png(&Svg::new(10.0, 20.0).finish(), 2.0).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR width and height, big-endian, at bytes 16..24.
        assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 20);
        assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 40);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(to_png("not svg at all", 1.0).is_err());
    }
}
