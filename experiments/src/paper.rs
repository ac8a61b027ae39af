//! The seed paper's results table (Christmann et al., IROS 2024, Table "Benchmark of task
//! performance and smoothness"): mean ± sd over 9 seeds, for setting our numbers beside theirs.
//!
//! Sm is on the paper's own scale ([`crate::smoothness::Convention::Paper`]). The paper prints
//! the Reacher and Lunar Sm columns multiplied by 10 ("Reacher ·10¹"); they are stored here
//! divided back, so Reacher's Vanilla Sm is 0.062.

/// One cell of the paper's table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PaperCell {
    pub return_mean: f64,
    pub return_sd: f64,
    pub sm_mean: f64,
    pub sm_sd: f64,
}

/// The paper's methods in its column order, by our preset names.
pub const METHODS: [&str; 8] =
    ["vanilla", "caps", "l2c2", "local_sn", "liu_lipschitz", "lipsnet", "lipsnet_caps", "lipsnet_l2c2"];

/// (task, [(return mean, sd); 8], [(Sm mean, sd); 8]) in [`METHODS`] order.
type TaskRow = (&'static str, [(f64, f64); 8], [(f64, f64); 8]);

const TABLE: [TaskRow; 8] = [
    (
        "pendulum",
        [
            (-944.0, 57.0),
            (-940.0, 51.0),
            (-962.0, 44.0),
            (-1099.0, 47.0),
            (-1056.0, 111.0),
            (-934.0, 445.0),
            (-737.0, 182.0),
            (-870.0, 172.0),
        ],
        [
            (0.77, 0.04),
            (0.73, 0.06),
            (0.73, 0.08),
            (0.40, 0.07),
            (0.49, 0.11),
            (0.94, 0.42),
            (0.31, 0.08),
            (0.64, 0.28),
        ],
    ),
    (
        "ant",
        [
            (833.0, 110.0),
            (1027.0, 135.0),
            (791.0, 104.0),
            (1108.0, 174.0),
            (137.0, 210.0),
            (959.0, 506.0),
            (1683.0, 228.0),
            (1684.0, 415.0),
        ],
        [
            (1.94, 0.57),
            (1.11, 0.40),
            (1.49, 0.43),
            (0.70, 0.29),
            (1.07, 0.28),
            (1.38, 0.36),
            (0.75, 0.10),
            (0.87, 0.17),
        ],
    ),
    (
        "reacher",
        [
            (-6.05, 0.46),
            (-5.98, 0.21),
            (-6.14, 0.49),
            (-8.73, 0.31),
            (-7.68, 0.86),
            (-6.34, 0.69),
            (-6.13, 0.30),
            (-6.27, 0.44),
        ],
        [
            (0.062, 0.108),
            (0.052, 0.005),
            (0.056, 0.009),
            (0.060, 0.011),
            (0.047, 0.013),
            (0.111, 0.123),
            (0.035, 0.005),
            (0.035, 0.011),
        ],
    ),
    (
        "lunar",
        [
            (170.0, 49.0),
            (-117.0, 43.0),
            (192.0, 32.0),
            (-126.0, 28.0),
            (92.0, 70.0),
            (114.0, 71.0),
            (-304.0, 22.0),
            (-281.0, 72.0),
        ],
        [
            (0.624, 0.705),
            (0.220, 0.066),
            (0.543, 0.078),
            (0.390, 0.036),
            (0.623, 0.076),
            (0.550, 0.296),
            (0.059, 0.011),
            (0.095, 0.021),
        ],
    ),
    (
        "shadow_hand",
        [
            (5025.0, 460.0),
            (4421.0, 576.0),
            (5190.0, 390.0),
            (166.0, 93.0),
            (1213.0, 538.0),
            (4784.0, 333.0),
            (3923.0, 347.0),
            (4913.0, 305.0),
        ],
        [(1.82, 0.09), (1.63, 0.15), (1.64, 0.07), (0.09, 0.08), (1.28, 0.2), (1.77, 0.07), (1.58, 0.06), (1.57, 0.08)],
    ),
    (
        "imitation",
        [
            (697.0, 19.0),
            (689.0, 26.0),
            (697.0, 17.0),
            (522.0, 132.0),
            (644.0, 53.0),
            (682.0, 27.0),
            (673.0, 27.0),
            (678.0, 33.0),
        ],
        [
            (0.68, 0.16),
            (0.70, 0.16),
            (0.52, 0.15),
            (0.63, 0.06),
            (0.66, 0.10),
            (0.65, 0.13),
            (0.60, 0.12),
            (0.52, 0.07),
        ],
    ),
    (
        "velocity",
        [
            (5.98, 0.05),
            (5.99, 0.03),
            (5.86, 0.04),
            (5.71, 0.19),
            (5.34, 0.12),
            (5.86, 0.12),
            (5.91, 0.06),
            (5.83, 0.13),
        ],
        [
            (0.40, 0.01),
            (0.40, 0.02),
            (0.52, 0.15),
            (0.35, 0.19),
            (0.24, 0.11),
            (0.30, 0.10),
            (0.28, 0.07),
            (0.26, 0.06),
        ],
    ),
    (
        "handstand",
        [
            (3.37, 0.10),
            (3.35, 0.06),
            (3.41, 0.06),
            (3.37, 0.07),
            (3.38, 0.03),
            (3.40, 0.06),
            (3.40, 0.06),
            (3.45, 0.05),
        ],
        [
            (0.64, 0.11),
            (0.63, 0.07),
            (0.56, 0.05),
            (0.58, 0.04),
            (0.60, 0.03),
            (0.55, 0.03),
            (0.56, 0.06),
            (0.46, 0.04),
        ],
    ),
];

/// The paper's cell for `task` × `method` (our task and preset names), if it has one.
pub fn cell(task: &str, method: &str) -> Option<PaperCell> {
    let m = METHODS.iter().position(|n| *n == method)?;
    let (_, ret, sm) = TABLE.iter().find(|(t, _, _)| *t == task)?;
    Some(PaperCell { return_mean: ret[m].0, return_sd: ret[m].1, sm_mean: sm[m].0, sm_sd: sm[m].1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_found_by_our_names_and_scaled_columns_are_unscaled() {
        let v = cell("pendulum", "vanilla").unwrap();
        assert_eq!((v.return_mean, v.return_sd, v.sm_mean, v.sm_sd), (-944.0, 57.0, 0.77, 0.04));
        assert_eq!(cell("reacher", "vanilla").unwrap().sm_mean, 0.062, "printed ·10¹ as 0.62");
        assert_eq!(cell("handstand", "lipsnet_l2c2").unwrap().sm_mean, 0.46);
        assert_eq!(cell("ant", "lipsnet_caps").unwrap().return_mean, 1683.0);
        assert!(cell("pendulum", "lipsnet+l2c2").is_none(), "combinations are not in the paper");
        assert!(cell("cartpole", "vanilla").is_none());
    }
}
