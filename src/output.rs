//! Writing frames to disk: the beauty image as an 8-bit PNG or as linear float OpenEXR, each
//! through a temporary file renamed into place, so an interrupted run never leaves a truncated
//! file. Every file luch writes (images, AOVs, profiles, CSV) goes through
//! [`write_atomically`].

use std::path::Path;
use std::sync::Mutex;

use crate::error::{Error, Result};
use crate::render::Frame;

/// The file formats of the beauty image, chosen by the output's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit RGB, sRGB-encoded (or linear with `OutputEncoding::Linear`): [`Frame::rgba8`].
    Png,
    /// 32-bit float linear RGB, unclamped: [`Frame::film`].
    Exr,
}

impl ImageFormat {
    pub const ALL: [ImageFormat; 2] = [ImageFormat::Png, ImageFormat::Exr];

    /// The file extension, lower case.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Exr => "exr",
        }
    }

    /// The format of `path` by its extension (any case), if it is one of [`ImageFormat::ALL`].
    pub fn of_path(path: &Path) -> Option<ImageFormat> {
        let ext = path.extension()?.to_str()?;
        ImageFormat::ALL
            .into_iter()
            .find(|f| f.extension().eq_ignore_ascii_case(ext))
    }
}

/// Writes the frame's beauty image at `path` in `format`.
pub fn write_image(frame: &Frame, path: &Path, format: ImageFormat) -> Result<()> {
    match format {
        ImageFormat::Png => write_png(frame, path),
        ImageFormat::Exr => write_exr(path, frame.width, frame.height, &frame.film),
    }
}

/// Writes the frame's RGBA8 pixels as an RGB PNG at `path`.
pub fn write_png(frame: &Frame, path: &Path) -> Result<()> {
    let output = |msg: String| Error::Output {
        path: path.to_path_buf(),
        msg,
    };
    let rgb: Vec<u8> = frame
        .rgba8
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let image = image::RgbImage::from_raw(frame.width, frame.height, rgb)
        .ok_or_else(|| output("pixel buffer does not match the image size".into()))?;
    write_atomically(path, |temp| {
        image
            .save_with_format(temp, image::ImageFormat::Png)
            .map_err(|e| e.to_string())
    })
}

/// Writes `width`×`height` row-major RGB floats as an OpenEXR file at `path`: channels R, G, B
/// in 32-bit float, ZIP-compressed scanlines in increasing order, so that the same pixels are
/// always the same file (a farm's merged image is the one-process render's, byte for byte).
pub fn write_exr(path: &Path, width: u32, height: u32, pixels: &[[f32; 3]]) -> Result<()> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, SmallVec,
        Vec2, WritableImage,
    };
    if pixels.len() != width as usize * height as usize {
        return Err(Error::Output {
            path: path.to_path_buf(),
            msg: "pixel buffer does not match the image size".into(),
        });
    }
    let channel = |name: &str, c: usize| {
        AnyChannel::new(
            name,
            FlatSamples::F32(pixels.iter().map(|p| p[c]).collect()),
        )
    };
    let channels: SmallVec<[AnyChannel<FlatSamples>; 4]> =
        [channel("R", 0), channel("G", 1), channel("B", 2)]
            .into_iter()
            .collect();
    let image = Image::from_layer(Layer::new(
        Vec2(width as usize, height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    ));
    write_atomically(path, |temp| {
        image.write().to_file(temp).map_err(|e| e.to_string())
    })
}

/// Held while a file is written and renamed into place, so that [`abort_process`] never ends
/// the process half-way through a write (which would leave a temporary file behind).
static WRITING: Mutex<()> = Mutex::new(());

/// Writes a file through `write` into a temporary file beside `path`, then renames it into
/// place; on failure the temporary file is removed and `path` is untouched.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&Path) -> std::result::Result<(), String>,
) -> Result<()> {
    let output = |msg: String| Error::Output {
        path: path.to_path_buf(),
        msg,
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| output("not a file path".into()))?
        .to_string_lossy();
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(output(format!(
            "directory {} does not exist",
            dir.display()
        )));
    }
    let temp = dir.join(temporary_name(&file_name));
    // A poisoned lock only means an earlier write panicked; it guards no data.
    let _writing = WRITING.lock().unwrap_or_else(|e| e.into_inner());
    let result = write(&temp)
        .and_then(|_| std::fs::rename(&temp, path).map_err(|e| e.to_string()))
        .map_err(output);
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

/// The name of the temporary file [`write_atomically`] writes `file_name` through:
/// `.<file_name>.<process id>.tmp`.
pub fn temporary_name(file_name: &str) -> String {
    format!(".{file_name}.{}.tmp", std::process::id())
}

/// Ends the process with `code` at once, except that a write in progress is first let finish
/// (or fail and clean up), so that no temporary or partial file is left behind. For a second
/// Ctrl-C, from any thread.
pub fn abort_process(code: i32) -> ! {
    // Held until the process is gone, so no other write can start.
    let _writing = WRITING.lock().unwrap_or_else(|e| e.into_inner());
    // Not `std::process::exit`: that runs the C library's exit handlers and static destructors,
    // the Vulkan driver's among them, while other threads are still inside the driver (a
    // render's submit, lavapipe's threads running a kernel), which crashed the process on
    // lavapipe (SIGSEGV or SIGABRT instead of `code`) in about one run in four. `_exit` ends it
    // at once; nothing is left to flush (stderr is unbuffered, and an aborted render prints
    // nothing more on stdout).
    #[cfg(unix)]
    // SAFETY: _exit is async-signal-safe and takes no pointers.
    unsafe {
        libc::_exit(code)
    }
    #[cfg(not(unix))]
    std::process::exit(code)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension_in_any_case() {
        let of = |p: &str| ImageFormat::of_path(Path::new(p));
        assert_eq!(of("a.png"), Some(ImageFormat::Png));
        assert_eq!(of("dir/a.PNG"), Some(ImageFormat::Png));
        assert_eq!(of("a.exr"), Some(ImageFormat::Exr));
        assert_eq!(of("a.Exr"), Some(ImageFormat::Exr));
        assert_eq!(of("a.jpg"), None);
        assert_eq!(of("a"), None);
        assert_eq!(of("a.png.tmp"), None);
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("luch-output-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.txt");
        let err = write_atomically(&path, |temp| {
            std::fs::write(temp, "half").unwrap();
            Err("disk full".into())
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        write_atomically(&path, |temp| {
            std::fs::write(temp, "whole").map_err(|e| e.to_string())
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "whole");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
