//! Which instruction set the contact law runs on, chosen at run time.

/// The instruction set of the pair law (the walls and the sums are the same code on every
/// path). Every path gives the same bits: see `lanes.rs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum KernelPath {
    /// One pair at a time, in `f64` scalars: the specification and the fallback.
    Scalar,
    /// Four pairs at a time in AVX2 registers (x86-64 only).
    Avx2,
    /// Eight pairs at a time in AVX-512 registers (x86-64 with AVX-512F and VL only).
    Avx512,
}

impl KernelPath {
    /// Every path, narrowest first.
    pub const ALL: [KernelPath; 3] = [KernelPath::Scalar, KernelPath::Avx2, KernelPath::Avx512];

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            KernelPath::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            KernelPath::Avx2 | KernelPath::Avx512 => false,
        }
    }

    /// The widest path this CPU supports.
    pub fn best() -> Self {
        Self::ALL
            .into_iter()
            .rev()
            .find(|p| p.supported())
            .unwrap_or(KernelPath::Scalar)
    }

    /// The path named by `GRIST_KERNEL` (`scalar`, `avx2`, `avx512`) when set and supported, else
    /// [`Self::best`]: for comparing paths in one build.
    pub fn from_env() -> Self {
        let named = std::env::var("GRIST_KERNEL").ok().and_then(|v| {
            Self::ALL
                .into_iter()
                .find(|p| format!("{p:?}").eq_ignore_ascii_case(v.trim()))
        });
        named.filter(|p| p.supported()).unwrap_or_else(Self::best)
    }
}

impl Default for KernelPath {
    fn default() -> Self {
        Self::from_env()
    }
}
