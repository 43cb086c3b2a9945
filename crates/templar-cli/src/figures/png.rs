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
///
/// The bytes of tiny-skia's `encode_png` (its demultiplication, the same encoder settings)
/// without its copy of the whole picture: the pixmap is ours, so it is demultiplied in place. A
/// figure is up to 19 MB of pixels (Fig. 5 at 1440 x 3320), and the copies were part of
/// `reproduce`'s peak memory.
pub fn to_png(svg: &str, scale: f32) -> Result<Vec<u8>> {
    let mut pixmap = render(svg, scale)?;
    let (width, height) = (pixmap.width(), pixmap.height());
    for pixel in pixmap.data_mut().chunks_exact_mut(4) {
        // Always `Some`: a rendered pixmap holds premultiplied colours (each channel <= alpha).
        if let Some(colour) =
            tiny_skia::PremultipliedColorU8::from_rgba(pixel[0], pixel[1], pixel[2], pixel[3])
        {
            let c = colour.demultiply();
            pixel.copy_from_slice(&[c.red(), c.green(), c.blue(), c.alpha()]);
        }
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().context("PNG encoding failed")?;
    writer
        .write_image_data(pixmap.data())
        .context("PNG encoding failed")?;
    writer.finish().context("PNG encoding failed")?;
    Ok(bytes)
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
    fn png_bytes_equal_tiny_skias_encoder() {
        // No background: antialiased edges, translucent fills and text leave pixels whose
        // alpha is neither 0 nor 255, which demultiplication changes.
        let document = r#"<svg xmlns="http://www.w3.org/2000/svg" width="64" height="48">
            <circle cx="40" cy="20" r="13.3" fill="steelblue" fill-opacity="0.35"/>
            <text x="4" y="30" font-size="20" fill="rgb(200, 40, 90)" fill-opacity="0.6">Tp</text>
            </svg>"#;
        let pixmap = render(document, 1.5).unwrap();
        let alpha = |p: &tiny_skia::PremultipliedColorU8| p.alpha();
        assert!(pixmap.pixels().iter().map(alpha).any(|a| a > 0 && a < 255));
        let expected = pixmap.encode_png().unwrap();
        assert_eq!(to_png(document, 1.5).unwrap(), expected);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(to_png("not svg at all", 1.0).is_err());
    }
}
