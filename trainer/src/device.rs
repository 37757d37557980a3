//! Where the networks run: the CPU by default, CUDA when asked and present;
//! the C allocator settings libtorch runs fast with on the CPU; and the
//! machine, in words, that a run trained and was evaluated on.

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

/// The environment variables that hold libtorch's CPU kernels to a narrower
/// instruction set (ATen's vectorised loops, MKL's GEMM, oneDNN's
/// convolutions). With none set each library takes the widest the CPU has,
/// and one seed trains other weights on an AVX-512 CPU than on an AVX2 one;
/// pinned to AVX2 an AVX-512 AMD EPYC trained the AVX2 EPYC's weights
/// (README, Reproducible).
pub const KERNEL_PINS: [&str; 5] = [
    "ATEN_CPU_CAPABILITY",
    "MKL_ENABLE_INSTRUCTIONS",
    "MKL_CBWR",
    "ONEDNN_MAX_CPU_ISA",
    "DNNL_MAX_CPU_ISA",
];

/// The machine, in words: cores, CPU model, its widest x86 vector
/// extension and any kernel pin in force, e.g. `2 cores, AMD EPYC
/// (family 25, model 17), AVX-512, kernels ATEN_CPU_CAPABILITY=avx2`. Training runs record it per
/// epoch and the evaluation per outcomes file, since the CPU's kernels
/// decide the weights one seed gives.
pub fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpu_model(&cpuinfo).unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let pins = kernel_pins(|name| std::env::var(name).ok());
    format!("{cores} cores, {model}{}{pins}", vector_width())
}

/// The first CPU's model name of a `/proc/cpuinfo` text, with its family
/// and model numbers where given: a VM may name two CPU generations alike
/// ("AMD EPYC" for a Zen 4 and a Zen 5, family 25 and 26), and their
/// kernels can train other weights from one seed.
fn cpu_model(cpuinfo: &str) -> Option<String> {
    let field = |key: &str| {
        cpuinfo
            .lines()
            .take_while(|l| !l.trim().is_empty())
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == key))
            .and_then(|l| l.split(':').nth(1))
            .map(|v| v.trim().to_string())
    };
    let name = field("model name")?;
    Some(match (field("cpu family"), field("model")) {
        (Some(f), Some(m)) => format!("{name} (family {f}, model {m})"),
        _ => name,
    })
}

/// `, kernels NAME=VALUE ...` for each of [`KERNEL_PINS`] that `lookup`
/// finds set (not empty); nothing when none is.
pub fn kernel_pins(lookup: impl Fn(&str) -> Option<String>) -> String {
    let set: Vec<String> = KERNEL_PINS
        .iter()
        .filter_map(|name| {
            let value = lookup(name)?;
            let value = value.trim();
            (!value.is_empty()).then(|| format!("{name}={value}"))
        })
        .collect();
    if set.is_empty() {
        String::new()
    } else {
        format!(", kernels {}", set.join(" "))
    }
}

/// The widest x86 vector extension the CPU has (what MKL and oneDNN pick
/// their kernels by, unpinned).
fn vector_width() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return ", AVX-512";
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return ", AVX2";
        }
    }
    ""
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_pins_name_each_variable_set_in_a_fixed_order() {
        assert_eq!(kernel_pins(|_| None), "");
        assert_eq!(kernel_pins(|_| Some("  ".into())), "");
        let env = |name: &str| match name {
            "ONEDNN_MAX_CPU_ISA" => Some("AVX2".to_string()),
            "ATEN_CPU_CAPABILITY" => Some("avx2".to_string()),
            _ => None,
        };
        assert_eq!(
            kernel_pins(env),
            ", kernels ATEN_CPU_CAPABILITY=avx2 ONEDNN_MAX_CPU_ISA=AVX2"
        );
    }

    #[test]
    fn the_machine_names_its_cores() {
        let m = machine();
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert!(m.starts_with(&format!("{cores} cores, ")), "{m}");
    }

    #[test]
    fn the_cpu_is_named_with_its_family_and_model() {
        let info = "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\n\
                    model\t\t: 17\nmodel name\t: AMD EPYC\nstepping\t: 0\n\n\
                    processor\t: 1\ncpu family\t: 99\n";
        assert_eq!(
            cpu_model(info).as_deref(),
            Some("AMD EPYC (family 25, model 17)")
        );
        // Without the numbers (another architecture): the name alone.
        assert_eq!(
            cpu_model("model name : Some CPU\n").as_deref(),
            Some("Some CPU")
        );
        assert_eq!(cpu_model("processor : 0\n"), None);
    }
}
