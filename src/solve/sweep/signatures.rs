//! The argument lists of the sweep's kernels (kernels/lb_sweep.cl), checked against the
//! compiled program when the sweeper is built and at every launch (cl/kernel.rs).

use crate::cl::kernel::KernelSig;

pub(super) const SOURCE: KernelSig = KernelSig::new(
    "lb_sweep_source",
    &[
        ("f", "float*"),
        ("src", "float*"),
        ("nu", "float*"),
        ("k", "float*"),
        ("p", "LbParams*"),
        ("rho", "float*"),
        ("rho_first", "uint"),
    ],
);
pub(super) const SOURCE_MIXED: KernelSig = KernelSig::new(
    "lb_sweep_source_mixed",
    &[
        ("f", "float*"),
        ("src", "float*"),
        ("nu", "float*"),
        ("wood_share", "float*"),
        ("k", "float*"),
        ("p", "LbParams*"),
        ("rho", "float*"),
        ("rho_first", "uint"),
    ],
);
pub(super) const ROWS: KernelSig = KernelSig::new(
    "lb_sweep_rows",
    &[
        ("f", "float*"),
        ("src", "float*"),
        ("diag", "float*"),
        ("lines", "uint*"),
        ("count", "uint"),
        ("i", "uint"),
        ("p", "LbParams*"),
    ],
);
pub(super) const LANES_SIG: KernelSig = KernelSig::new(
    "lb_sweep_lanes",
    &[
        ("f", "float*"),
        ("src", "float*"),
        ("diag", "float*"),
        ("lines", "uint*"),
        ("count", "uint"),
        ("i", "uint"),
        ("lane_step", "uint"),
        ("p", "LbParams*"),
    ],
);
pub(super) const PLANES: KernelSig = KernelSig::new(
    "lb_sweep_planes",
    &[
        ("f", "float*"),
        ("src", "float*"),
        ("diag", "float*"),
        ("i", "uint"),
        ("tile", "uint"),
        ("ground_lo", "uint"),
        ("p", "LbParams*"),
    ],
);
pub(super) const DIAGONALS: KernelSig = KernelSig::new(
    "lb_sweep_diagonals",
    &[
        ("nu", "float*"),
        ("nu_edge", "float*"),
        ("share", "float*"),
        ("axial", "float*"),
        ("edge", "float*"),
        ("k", "float4"),
        ("mixed", "uint"),
    ],
);
pub(super) const BEAM_PLANES: KernelSig = KernelSig::new(
    "lb_sweep_beam_planes",
    &[
        ("f", "float*"),
        ("dens", "float*"),
        ("sigma_t", "float"),
        ("i", "uint"),
        ("tile", "uint"),
        ("ground_lo", "uint"),
        ("p", "LbParams*"),
    ],
);
pub(super) const BEAM_X: KernelSig = KernelSig::new(
    "lb_sweep_beam_x",
    &[
        ("f", "float*"),
        ("dens", "float*"),
        ("sigma_t", "float"),
        ("i", "uint"),
        ("p", "LbParams*"),
    ],
);
pub(super) const BEAM_START: KernelSig = KernelSig::new(
    "lb_sweep_beam_start",
    &[("f", "float*"), ("p", "LbParams*")],
);
pub(super) const BEAM_GROUND: KernelSig = KernelSig::new(
    "lb_sweep_beam_ground",
    &[("f", "float*"), ("held", "float*"), ("p", "LbParams*")],
);
pub(super) const GROUND: KernelSig =
    KernelSig::new("lb_sweep_ground", &[("f", "float*"), ("p", "LbParams*")]);
pub(super) const CHANGE: KernelSig = KernelSig::new(
    "lb_sweep_change",
    &[
        ("rho", "float*"),
        ("prev", "float*"),
        ("start", "float*"),
        ("mask", "uchar*"),
        ("out", "float*"),
        ("p", "LbParams*"),
        ("first", "uint"),
    ],
);

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[
    &SOURCE,
    &SOURCE_MIXED,
    &ROWS,
    &LANES_SIG,
    &PLANES,
    &DIAGONALS,
    &BEAM_PLANES,
    &BEAM_X,
    &BEAM_START,
    &BEAM_GROUND,
    &GROUND,
    &CHANGE,
];
