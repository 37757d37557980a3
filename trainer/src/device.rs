//! Where the networks run: the CPU by default, CUDA when asked and present;
//! and the C allocator settings libtorch runs fast with on the CPU.

use std::str::FromStr;

use crate::error::{Error, Result};

/// The `--device` choice.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DeviceChoice {
    /// The CPU.
    #[default]
    Cpu,
    /// The first CUDA GPU.
    Cuda,
    /// CUDA if present, else the CPU.
    Auto,
}

impl FromStr for DeviceChoice {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "cpu" => Ok(Self::Cpu),
            "cuda" => Ok(Self::Cuda),
            "auto" => Ok(Self::Auto),
            other => Err(format!("unknown device '{other}' (cpu, cuda or auto)")),
        }
    }
}

impl DeviceChoice {
    /// The tch device.
    ///
    /// # Errors
    /// [`Error::Config`] if CUDA is asked for and not available.
    pub fn device(self) -> Result<tch::Device> {
        match self {
            Self::Cpu => Ok(tch::Device::Cpu),
            Self::Cuda if tch::Cuda::is_available() => Ok(tch::Device::Cuda(0)),
            Self::Cuda => Err(Error::Config(
                "--device cuda: no CUDA device is available (libtorch sees none)".into(),
            )),
            Self::Auto => Ok(tch::Device::cuda_if_available()),
        }
    }
}

/// glibc's malloc settings for libtorch on the CPU, as a `GLIBC_TUNABLES`
/// value (glibc reads it only when a process starts: the `actaim` binary
/// re-executes itself once with it, and `bench train` gives it to its
/// PyTorch twin). libtorch allocates every tensor with malloc. By default
/// glibc serves a large block from fresh `mmap`ed pages, unmaps it when
/// freed and trims the heap's free top, so each training step faulted in,
/// and the kernel zeroed, hundreds of MB in 4 KB pages: 190,000 page
/// faults/s and half of the CPU time in the kernel on the 2-core VM.
/// Blocks up to 32 MB (glibc's maximum) now come from the heap, whose top
/// is kept (up to 2 GB) and grown 256 MB at a time, and what is still
/// mapped uses transparent huge pages. `actaim bench train` measured
/// ActAIM's step 1.6x faster (README, Performance).
pub const MALLOC_TUNABLES: &str = "glibc.malloc.mmap_threshold=33554432:\
    glibc.malloc.trim_threshold=2147483647:glibc.malloc.top_pad=268435456:\
    glibc.malloc.hugetlb=1";
