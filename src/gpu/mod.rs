//! What the host and the kernels share: constants, `#[repr(C)]` structs and the compiled SPIR-V.

mod constants;
mod types;

pub use constants::*;
pub use types::*;

/// The kernels compiled by build.rs.
pub mod kernels {
    include!(concat!(env!("OUT_DIR"), "/kernels.rs"));

    /// The optimised SPIR-V of a kernel by its name (`shade`, `shade_float_film`, ...).
    pub fn spirv(name: &str) -> Option<&'static [u8]> {
        SPIRV
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, bytes)| *bytes)
    }
}
