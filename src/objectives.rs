//! Pareto objectives from the config (`[objectives]`) and the hypervolume of a
//! front (docs/model.md §8).
//!
//! Any numeric column of sweep.csv can be minimised or maximised, 2 to 4 in
//! all; the default is mix kWh/h against the mix hour's mean throttle, both
//! minimised: energy against reserve (README, "The default objectives"). The
//! method paper's pair (mix kWh/h, installed kW) is [`Objective::paper_pair`].
//! A maximised objective is ranked as its negative.
//!
//! Hypervolume: each objective is normalised over the feasible designs,
//! (x − min)/(max − min) for a minimised one and (max − x)/(max − min) for a
//! maximised one (0 where max = min), so every design lies in [0, 1]^m and
//! lower is better; the reference point is 1.1 in every objective (the usual
//! 10 % margin, so the extremes of the front count). The figure is the volume
//! the front dominates inside [0, 1.1]^m divided by 1.1^m: 0 for a front at
//! the reference corner, 1 − 0 for a single design at the ideal point.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Columns that are not numbers, or that the ranking itself writes.
pub const NOT_OBJECTIVES: [&str; 8] = [
    "candidate_id",
    "topology",
    "machine_front",
    "machine_rear",
    "feasible",
    "infeasible_reason",
    "pareto_rank",
    "crowding",
];

/// Reference point of the normalised hypervolume in every objective.
pub const HV_REFERENCE: f64 = 1.1;

/// `[objectives]`: sweep.csv columns to minimise and to maximise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectivesConfig {
    pub minimise: Vec<String>,
    pub maximise: Vec<String>,
}

impl Default for ObjectivesConfig {
    fn default() -> Self {
        Self {
            minimise: vec![
                "mix_energy_kwh_per_h".into(),
                "mix_mean_throttle_pct".into(),
            ],
            maximise: Vec::new(),
        }
    }
}

/// One objective: a sweep.csv column and its sense.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Objective {
    pub column: String,
    pub maximise: bool,
}

impl Objective {
    /// The default: mix kWh/h and mix mean throttle, both minimised.
    pub fn defaults() -> Vec<Objective> {
        ObjectivesConfig::default().list()
    }
    /// The method paper's pair: mix kWh/h and installed kW, both minimised
    /// (on this model one design is near the best in both: README, "The
    /// default objectives").
    pub fn paper_pair() -> Vec<Objective> {
        ["mix_energy_kwh_per_h", "installed_power_kw"]
            .map(|c| Objective {
                column: c.into(),
                maximise: false,
            })
            .to_vec()
    }
    /// "min mix_energy_kwh_per_h" / "max …".
    pub fn label(&self) -> String {
        format!(
            "{} {}",
            if self.maximise { "max" } else { "min" },
            self.column
        )
    }
}

impl ObjectivesConfig {
    /// Minimised ones first, each list in its order.
    pub fn list(&self) -> Vec<Objective> {
        let min = self.minimise.iter().map(|c| Objective {
            column: c.clone(),
            maximise: false,
        });
        let max = self.maximise.iter().map(|c| Objective {
            column: c.clone(),
            maximise: true,
        });
        min.chain(max).collect()
    }

    /// What can be checked without the cycles: 2–4 objectives, none twice,
    /// none of the non-numeric or ranking columns. (field, value, reason).
    pub fn structure_error(&self) -> Option<(String, String, String)> {
        let n = self.minimise.len() + self.maximise.len();
        if !(2..=4).contains(&n) {
            return Some((
                "objectives".into(),
                format!("{n} objectives"),
                "give 2 to 4 objectives in minimise and maximise together".into(),
            ));
        }
        let mut seen = std::collections::BTreeSet::new();
        for (list, names) in [("minimise", &self.minimise), ("maximise", &self.maximise)] {
            for c in names {
                let field = format!("objectives.{list}");
                if NOT_OBJECTIVES.contains(&c.as_str()) {
                    return Some((
                        field,
                        c.clone(),
                        "is not a numeric design measure (identifiers, flags and the ranking's own columns cannot be objectives)".into(),
                    ));
                }
                if !seen.insert(c.as_str()) {
                    return Some((field, c.clone(), "is listed twice".into()));
                }
            }
        }
        None
    }
}

/// The index of every objective's column in `header`, or an error naming the
/// config (`source`), field and value of the first that is not a column, or
/// not a numeric one.
pub fn resolve(objectives: &[Objective], header: &[String], source: &str) -> Result<Vec<usize>> {
    objectives
        .iter()
        .map(|o| {
            let list = if o.maximise { "maximise" } else { "minimise" };
            let bad = |reason: String| Error::Config {
                source_name: source.into(),
                field: format!("objectives.{list}"),
                value: o.column.clone(),
                reason,
            };
            let k = header.iter().position(|h| *h == o.column).ok_or_else(|| {
                let close: Vec<&str> = header
                    .iter()
                    .filter(|h| h.contains(o.column.as_str()) || o.column.contains(h.as_str()))
                    .map(String::as_str)
                    .take(4)
                    .collect();
                bad(if close.is_empty() {
                    "is not a column of sweep.csv for these cycles and designs (out/README.md lists them)".into()
                } else {
                    format!("is not a column of sweep.csv; similar: {}", close.join(", "))
                })
            })?;
            if NOT_OBJECTIVES.contains(&o.column.as_str()) || o.column.ends_with("_completed") {
                return Err(bad("is not a numeric design measure".into()));
            }
            Ok(k)
        })
        .collect()
}

/// Objective values to minimise: a maximised column's value negated.
pub fn ranked(objectives: &[Objective], values: &[f64]) -> Vec<f64> {
    objectives
        .iter()
        .zip(values)
        .map(|(o, &v)| if o.maximise { -v } else { v })
        .collect()
}

/// The normalised hypervolume (module doc) of `points` (values to minimise,
/// every point of the feasible set; the front is found here). NaN values
/// count as the worst. None for an empty set.
pub fn normalised_hypervolume(points: &[Vec<f64>]) -> Option<f64> {
    let m = points.first()?.len();
    let mut lo = vec![f64::INFINITY; m];
    let mut hi = vec![f64::NEG_INFINITY; m];
    for p in points {
        for k in 0..m {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let norm: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            (0..m)
                .map(|k| {
                    if !p[k].is_finite() {
                        HV_REFERENCE
                    } else if hi[k] > lo[k] {
                        (p[k] - lo[k]) / (hi[k] - lo[k])
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    // Dominated points add nothing; leaving them out keeps the slicing, which
    // is quadratic in the points it is given, to the front.
    let front: Vec<Vec<f64>> = crate::pareto::non_dominated_fronts(&norm)
        .swap_remove(0)
        .into_iter()
        .map(|i| norm[i].clone())
        .collect();
    let reference = vec![HV_REFERENCE; m];
    Some(hypervolume(&front, &reference) / HV_REFERENCE.powi(m as i32))
}

/// Volume of the region dominated by `points` (minimised) and bounded by
/// `reference`: slicing by the last objective (HSO, While et al. 2006), exact,
/// O(n^(m−1)) for m ≥ 3; points not strictly better than the reference in
/// every objective add nothing.
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> f64 {
    let m = reference.len();
    let mut pts: Vec<&Vec<f64>> = points
        .iter()
        .filter(|p| p.len() == m && (0..m).all(|k| p[k] < reference[k]))
        .collect();
    if pts.is_empty() {
        return 0.0;
    }
    if m == 1 {
        let best = pts.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        return reference[0] - best;
    }
    pts.sort_by(|a, b| a[m - 1].total_cmp(&b[m - 1]));
    let mut volume = 0.0;
    for i in 0..pts.len() {
        let top = if i + 1 < pts.len() {
            pts[i + 1][m - 1]
        } else {
            reference[m - 1]
        };
        let depth = top - pts[i][m - 1];
        if depth <= 0.0 {
            continue;
        }
        let slice: Vec<Vec<f64>> = pts[..=i].iter().map(|p| p[..m - 1].to_vec()).collect();
        volume += hypervolume(&slice, &reference[..m - 1]) * depth;
    }
    volume
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn two_objective_fronts_by_hand() {
        let r = [4.0, 4.0];
        // one point (1, 2): (4 − 1)·(4 − 2) = 6
        close(hypervolume(&[vec![1.0, 2.0]], &r), 6.0);
        // staircase (1, 3), (2, 2), (3, 1): 3·1 + 2·1 + 1·1 … as slabs:
        // y ∈ [1, 2): x from 3 → 1·1; y ∈ [2, 3): x from 2 → 2·1; y ∈ [3, 4): x from 1 → 3·1 = 6
        close(
            hypervolume(&[vec![1.0, 3.0], vec![2.0, 2.0], vec![3.0, 1.0]], &r),
            6.0,
        );
        // a dominated point changes nothing; one outside the reference neither
        close(
            hypervolume(
                &[
                    vec![1.0, 3.0],
                    vec![2.0, 2.0],
                    vec![3.0, 1.0],
                    vec![3.0, 3.0],
                    vec![5.0, 0.0],
                ],
                &r,
            ),
            6.0,
        );
        close(hypervolume(&[], &r), 0.0);
    }

    #[test]
    fn three_objectives_by_hand() {
        let r = [2.0, 2.0, 2.0];
        // the ideal corner alone: the whole 2³ box
        close(hypervolume(&[vec![0.0, 0.0, 0.0]], &r), 8.0);
        // (0, 1, 1) and (1, 0, 1) and (1, 1, 0): the union of three 2×1×1 boxes
        // = 3·2 − 3·1 (pairwise overlaps 1×1×1) + 1 (triple overlap) = 4
        close(
            hypervolume(
                &[
                    vec![0.0, 1.0, 1.0],
                    vec![1.0, 0.0, 1.0],
                    vec![1.0, 1.0, 0.0],
                ],
                &r,
            ),
            4.0,
        );
    }

    #[test]
    fn normalised_hypervolume_of_a_point_and_a_line() {
        // one design: normalised to the origin, it dominates the whole box
        close(normalised_hypervolume(&[vec![5.0, 7.0]]).unwrap(), 1.0);
        // two designs at opposite corners (0, 1) and (1, 0) of the unit box:
        // slabs y ∈ [0, 1): x from 1 → 0.1·1; y ∈ [1, 1.1): x from 0 → 1.1·0.1; = 0.21 / 1.21
        let hv = normalised_hypervolume(&[vec![1.0, 20.0], vec![2.0, 10.0]]).unwrap();
        close(hv, 0.21 / 1.21);
        assert!(normalised_hypervolume(&[]).is_none());
        // dominated designs inside the same bounds change nothing
        let with_dominated = [
            vec![1.0, 20.0],
            vec![2.0, 20.0],
            vec![1.5, 20.0],
            vec![2.0, 15.0],
            vec![2.0, 10.0],
        ];
        close(
            normalised_hypervolume(&with_dominated).unwrap(),
            0.21 / 1.21,
        );
    }

    #[test]
    fn structure_is_checked() {
        let mut c = ObjectivesConfig::default();
        assert!(c.structure_error().is_none());
        c.minimise.clear();
        assert_eq!(c.structure_error().unwrap().0, "objectives");
        c.minimise = vec!["a".into(), "a".into()];
        assert_eq!(c.structure_error().unwrap().1, "a");
        c.minimise = vec!["topology".into(), "b".into()];
        assert_eq!(c.structure_error().unwrap().0, "objectives.minimise");
        c.minimise = vec!["x".into()];
        c.maximise = vec!["y".into(), "z".into(), "w".into(), "v".into()];
        assert!(c.structure_error().is_some());
    }

    #[test]
    fn columns_resolve_or_are_named() {
        let header: Vec<String> = ["candidate_id", "installed_power_kw", "tillage_kwh_per_ha"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let obj = |c: &str, maximise| Objective {
            column: c.into(),
            maximise,
        };
        assert_eq!(
            resolve(
                &[
                    obj("tillage_kwh_per_ha", false),
                    obj("installed_power_kw", true)
                ],
                &header,
                "c.toml"
            )
            .unwrap(),
            vec![2, 1]
        );
        match resolve(&[obj("kwh_per_ha", false)], &header, "c.toml") {
            Err(Error::Config {
                field,
                value,
                reason,
                ..
            }) => {
                assert_eq!(
                    (field.as_str(), value.as_str()),
                    ("objectives.minimise", "kwh_per_ha")
                );
                assert!(reason.contains("tillage_kwh_per_ha"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            ranked(&[obj("a", false), obj("b", true)], &[2.0, 3.0]),
            vec![2.0, -3.0]
        );
    }
}
