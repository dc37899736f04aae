//! The library's error type: every failure names the thing that failed.

use std::path::PathBuf;

use ash::vk;

/// Everything the library can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene file could not be read from disk.
    #[error("{}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The scene file is malformed or holds an invalid value.
    #[error("{}:{line}:{col}: {msg}", path.display())]
    Scene {
        path: PathBuf,
        line: usize,
        col: usize,
        msg: String,
    },
    /// A value given on the command line or through the API is out of range.
    #[error("invalid {what}: {msg}")]
    InvalidArgument { what: &'static str, msg: String },
    /// The Vulkan loader library could not be found or opened.
    #[error("cannot load the Vulkan loader ({msg}); install it, e.g. `apt-get install libvulkan1 mesa-vulkan-drivers` on Debian/Ubuntu")]
    NoLoader { msg: String },
    /// No Vulkan device is present, or none matches the selection.
    #[error("{msg}")]
    NoDevice { msg: String },
    /// The chosen device cannot run luch, or cannot run this request.
    #[error("device {device}: {msg}")]
    Unsupported { device: String, msg: String },
    /// A Vulkan call returned an error code.
    #[error("{call} failed: {result}")]
    Vulkan {
        call: &'static str,
        result: vk::Result,
    },
    /// GPU memory could not be allocated for a named resource.
    #[error("cannot allocate {name} ({size} bytes): {msg}")]
    Allocation {
        name: String,
        size: u64,
        msg: String,
    },
    /// Writing the output image failed.
    #[error("cannot write {}: {msg}", path.display())]
    Output { path: PathBuf, msg: String },
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Adds the name of the Vulkan call to an `ash` result.
pub(crate) trait VkContext<T> {
    fn call(self, call: &'static str) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, vk::Result> {
    fn call(self, call: &'static str) -> Result<T> {
        self.map_err(|result| Error::Vulkan { call, result })
    }
}
