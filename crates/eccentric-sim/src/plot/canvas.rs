//! The figures' canvas: plotters' RGB bitmap, with the pixels of every text it draws
//! remembered for the next time the same text is drawn.
//!
//! plotters draws a text by laying out and rasterising its glyphs (`ab_glyph`) at every
//! use; a figure's tick labels, axis names and legend entries are mostly the same few
//! strings in the same font, and their rasterisation was a fifth of the drawing of a
//! figure (10.1M of the 49.9M instructions of the AEC's Fig. 2 figure). [`Canvas`]
//! forwards every operation to the bitmap unchanged except `draw_text`, which it
//! implements as plotters' own default does (the layout box, the anchor's offset, the
//! transform, the bounds check, one `draw_pixel` per covered pixel in the rasteriser's
//! order) from the rasteriser's output kept per thread, keyed by everything that output
//! depends on: the text, the font's family, style and size, and the colour. The pixels
//! written are the same, so the figures are the same bytes (tested).

use plotters::backend::BitMapBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};
use plotters_bitmap::BitMapBackendError;
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// The most texts a thread remembers; past it the memory is cleared and refilled (a
/// text is a few hundred pixels: about 10 MB at most).
const REMEMBERED: usize = 2048;

/// What the rasteriser's output depends on.
#[derive(PartialEq, Eq, Hash)]
struct Key {
    text: String,
    family: String,
    style: &'static str,
    size: u64,
    rgb: (u8, u8, u8),
    alpha: u64,
}

/// A text's layout box and its pixels, relative to the origin the rasteriser drew at.
struct Raster {
    layout: ((i32, i32), (i32, i32)),
    pixels: Vec<(i32, i32, BackendColor)>,
}

thread_local! {
    static TEXTS: RefCell<HashMap<Key, Rc<Raster>>> = RefCell::new(HashMap::new());
}

/// plotters' bitmap, with its texts remembered.
pub struct Canvas<'a> {
    bitmap: BitMapBackend<'a>,
}

impl<'a> Canvas<'a> {
    /// A canvas drawing into `rgb` (three bytes a pixel, row by row) of `size`.
    pub fn with_buffer(rgb: &'a mut [u8], size: (u32, u32)) -> Self {
        Canvas {
            bitmap: BitMapBackend::with_buffer(rgb, size),
        }
    }
}

fn style_name(style: &impl BackendTextStyle) -> &'static str {
    use plotters_backend::FontStyle;
    match style.style() {
        FontStyle::Normal => "normal",
        FontStyle::Oblique => "oblique",
        FontStyle::Italic => "italic",
        FontStyle::Bold => "bold",
    }
}

/// The text's raster, from the thread's memory or rasterised now.
fn raster<S: BackendTextStyle>(
    text: &str,
    style: &S,
) -> Result<Rc<Raster>, DrawingErrorKind<BitMapBackendError>> {
    let color = style.color();
    let key = Key {
        text: text.to_owned(),
        family: style.family().as_str().to_owned(),
        style: style_name(style),
        size: style.size().to_bits(),
        rgb: color.rgb,
        alpha: color.alpha.to_bits(),
    };
    if let Some(r) = TEXTS.with_borrow(|m| m.get(&key).cloned()) {
        return Ok(r);
    }
    let font_error = |e: S::FontError| DrawingErrorKind::FontError(Box::new(e));
    let layout = style.layout_box(text).map_err(font_error)?;
    let mut pixels = Vec::new();
    style
        .draw(text, (0, 0), |x, y, c| {
            pixels.push((x, y, c));
            Ok::<(), BitMapBackendError>(())
        })
        .map_err(font_error)?
        .map_err(DrawingErrorKind::DrawingError)?;
    let r = Rc::new(Raster { layout, pixels });
    TEXTS.with_borrow_mut(|m| {
        if m.len() >= REMEMBERED {
            m.clear();
        }
        m.insert(key, Rc::clone(&r));
    });
    Ok(r)
}

impl DrawingBackend for Canvas<'_> {
    type ErrorType = BitMapBackendError;

    fn get_size(&self) -> (u32, u32) {
        self.bitmap.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (iw, ih): (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.blit_bitmap(pos, (iw, ih), src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<BitMapBackendError>> {
        self.bitmap.estimate_text_size(text, style)
    }

    /// plotters' default `draw_text`, step for step, on the remembered raster.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<BitMapBackendError>> {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        let r = raster(text, style)?;
        let ((min_x, min_y), (max_x, max_y)) = r.layout;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let (w, h) = self.get_size();
        for &(x, y, color) in &r.pixels {
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                self.bitmap.draw_pixel((x, y), color)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::coord::Shift;
    use plotters::prelude::*;
    use plotters_backend::text_anchor::Pos;

    /// Texts of several anchors, rotations, sizes and colours, each drawn twice and some
    /// partly off the canvas.
    fn texts<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) {
        area.fill(&WHITE).unwrap();
        let colors = [BLACK.to_rgba(), RED.to_rgba(), BLUE.mix(0.5)];
        for (i, text) in ["0", "10", "−2.5", "t (s)", "10", "0", "velocity (rad/s)"]
            .iter()
            .enumerate()
        {
            for (j, (anchor, transform)) in [
                (Pos::new(HPos::Left, VPos::Top), FontTransform::None),
                (
                    Pos::new(HPos::Center, VPos::Center),
                    FontTransform::Rotate90,
                ),
                (
                    Pos::new(HPos::Right, VPos::Bottom),
                    FontTransform::Rotate270,
                ),
            ]
            .into_iter()
            .enumerate()
            {
                let style = ("sans-serif", 11.0 + 4.0 * j as f64)
                    .into_font()
                    .transform(transform)
                    .color(&colors[(i + j) % 3])
                    .pos(anchor);
                let at = (-10 + 47 * i as i32, 20 + 70 * j as i32);
                area.draw_text(text, &style, at).unwrap();
            }
        }
    }

    /// The canvas writes the pixels plotters' bitmap writes, on the first drawing (the
    /// texts rasterised) and on the next (from the thread's memory).
    #[test]
    fn remembered_texts_are_the_pixels_plotters_draws() {
        super::super::register_font();
        let (w, h) = (320u32, 200u32);
        let mut plain = vec![0u8; 3 * (w * h) as usize];
        texts(&BitMapBackend::with_buffer(&mut plain, (w, h)).into_drawing_area());
        let mut cached = vec![0u8; 3 * (w * h) as usize];
        texts(&Canvas::with_buffer(&mut cached, (w, h)).into_drawing_area());
        let mut again = vec![0u8; 3 * (w * h) as usize];
        texts(&Canvas::with_buffer(&mut again, (w, h)).into_drawing_area());
        assert!(plain.iter().any(|&b| b != 255), "something was drawn");
        assert!(plain == cached, "the first drawing differs from plotters'");
        assert!(
            plain == again,
            "the remembered drawing differs from plotters'"
        );
    }
}
