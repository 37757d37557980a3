//! Where the networks run: the CPU by default, CUDA when asked and present.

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
