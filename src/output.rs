//! Writing frames to disk: PNG through a temporary file renamed into place, so an interrupted
//! run never leaves a truncated image.

use std::path::Path;

use crate::error::{Error, Result};
use crate::render::Frame;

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
    let temp = dir.join(format!(".{file_name}.{}.tmp", std::process::id()));
    let result = write(&temp)
        .and_then(|_| std::fs::rename(&temp, path).map_err(|e| e.to_string()))
        .map_err(output);
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}
