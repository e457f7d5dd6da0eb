//! Shards: a deterministic part of the candidate list for one job of a
//! scheduler array. `K/N` is 1-based (shard 1/4 … 4/4, like `m/n` in common
//! CLIs); the schedulers' 0-based or offset indices are converted by
//! [`Shard::from_env`]. Assignment is strided (candidate id ≡ K−1 mod N): the
//! ids enumerate topology by topology and power by power, so contiguous
//! blocks would give one shard all the big two-gear designs; a stride gives
//! every shard the same mix and the same cost within one candidate.

use std::fmt;

/// Shard K of N (1 ≤ K ≤ N).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// A shard that cannot be formed, with what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ShardError(pub String);

impl Shard {
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    pub fn new(index: usize, count: usize) -> Result<Shard, ShardError> {
        if count == 0 {
            return Err(ShardError("the shard count must be at least 1".into()));
        }
        if index == 0 || index > count {
            return Err(ShardError(format!(
                "shard {index}/{count}: the index is 1-based and must be in 1..={count}"
            )));
        }
        Ok(Shard { index, count })
    }

    /// "K/N", 1-based.
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let bad = || {
            ShardError(format!(
                "--shard: value '{s}': expected K/N with 1 ≤ K ≤ N (1-based), e.g. 1/4"
            ))
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        Shard::new(k, n).map_err(|e| ShardError(format!("--shard: value '{s}': {e}")))
    }

    /// The shard from a scheduler's array variables, with a line saying
    /// where it came from. `get` reads a variable (the process environment in
    /// the CLI); `count` is `--shard-count` where given. Tried in order:
    /// - Slurm: `SLURM_ARRAY_TASK_ID` with `SLURM_ARRAY_TASK_COUNT`,
    ///   `SLURM_ARRAY_TASK_MIN` (default 0) and `SLURM_ARRAY_TASK_STEP`
    ///   (default 1): K = (ID − MIN)/STEP + 1, N = COUNT.
    /// - Kubernetes Indexed Job: `JOB_COMPLETION_INDEX` (0-based), N from
    ///   `--shard-count` or `TRACTOR_SWEEP_SHARD_COUNT` (Kubernetes does not
    ///   export the completion count).
    /// - AWS Batch array: `AWS_BATCH_JOB_ARRAY_INDEX` (0-based), N from
    ///   `--shard-count`, `TRACTOR_SWEEP_SHARD_COUNT` or `AWS_BATCH_JOB_ARRAY_SIZE`.
    pub fn from_env(
        get: &dyn Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<(Shard, String), ShardError> {
        let num = |name: &str| env_num(get, name);
        let given = count.or(num("TRACTOR_SWEEP_SHARD_COUNT")?);
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            return Shard::from_slurm(get, id, given);
        }
        let indexed = [
            ("JOB_COMPLETION_INDEX", "Kubernetes Indexed Job", None),
            (
                "AWS_BATCH_JOB_ARRAY_INDEX",
                "AWS Batch array",
                Some("AWS_BATCH_JOB_ARRAY_SIZE"),
            ),
        ];
        for (var, what, size_var) in indexed {
            let Some(i) = num(var)? else { continue };
            return Shard::from_index(get, (var, what, size_var), i, given);
        }
        Err(ShardError(
            "--shard-from-env: none of SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX, \
             AWS_BATCH_JOB_ARRAY_INDEX is set"
                .into(),
        ))
    }

    /// Slurm's array task `id`; `given` is the count from `--shard-count` or
    /// `TRACTOR_SWEEP_SHARD_COUNT`, which must agree.
    fn from_slurm(
        get: &dyn Fn(&str) -> Option<String>,
        id: usize,
        given: Option<usize>,
    ) -> Result<(Shard, String), ShardError> {
        let num = |name: &str| env_num(get, name);
        let n = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
            ShardError("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".into())
        })?;
        if let Some(c) = given.filter(|&c| c != n) {
            return Err(ShardError(format!(
                "the shard count {c} (--shard-count or TRACTOR_SWEEP_SHARD_COUNT) \
                 differs from SLURM_ARRAY_TASK_COUNT = {n}"
            )));
        }
        let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
        if id < min || !(id - min).is_multiple_of(step) {
            return Err(ShardError(format!(
                "SLURM_ARRAY_TASK_ID = {id} is not MIN + k·STEP (MIN {min}, STEP {step}): \
                 use a plain range such as --array=0-{}",
                n.saturating_sub(1)
            )));
        }
        let k = (id - min) / step;
        let shard = Shard::new(k + 1, n).map_err(|e| {
            ShardError(format!(
                "SLURM_ARRAY_TASK_ID = {id} (MIN {min}, STEP {step}) gives index {k}, \
                 outside the {n} tasks of SLURM_ARRAY_TASK_COUNT: the array must be one \
                 plain range ({e})"
            ))
        })?;
        Ok((
            shard,
            format!(
                "shard {shard} from Slurm: SLURM_ARRAY_TASK_ID={id}, MIN {min}, STEP {step}, COUNT {n}"
            ),
        ))
    }

    /// A 0-based index `i` from `var` (of `what`), the count from `given` or
    /// `size_var`.
    fn from_index(
        get: &dyn Fn(&str) -> Option<String>,
        (var, what, size_var): (&str, &str, Option<&str>),
        i: usize,
        given: Option<usize>,
    ) -> Result<(Shard, String), ShardError> {
        let size = match size_var {
            Some(v) => env_num(get, v)?,
            None => None,
        };
        let n = match (given, size) {
            (Some(c), Some(s)) if c != s => {
                return Err(ShardError(format!(
                    "the shard count {c} differs from {} = {s}",
                    size_var.unwrap_or_default()
                )))
            }
            (Some(c), _) => c,
            (None, Some(s)) => s,
            (None, None) => {
                return Err(ShardError(format!(
                    "{var} is set ({what}) but not the shard count: give --shard-count N \
                     or set TRACTOR_SWEEP_SHARD_COUNT (the job's completions / array size)"
                )))
            }
        };
        let shard = Shard::new(i + 1, n).map_err(|_| {
            ShardError(format!(
                "{var} = {i} is outside the shard count {n} (indices run 0..{n})"
            ))
        })?;
        Ok((
            shard,
            format!("shard {shard} from {what}: {var}={i}, count {n}"),
        ))
    }

    /// The candidate ids 0..n of this shard: id ≡ K−1 (mod N), ascending.
    pub fn ids(&self, n: usize) -> Vec<usize> {
        (self.index - 1..n).step_by(self.count).collect()
    }

    pub fn contains(&self, id: usize) -> bool {
        id % self.count == self.index - 1
    }

    pub fn is_whole(&self) -> bool {
        self.count == 1
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Ascending ids written compactly: "0..=71" for a run, "1..=69 step 4" for
/// an arithmetic progression, else ranges "0-3,7,9-12"; "" when empty.
pub fn compact_ids(ids: &[usize]) -> String {
    match ids {
        [] => String::new(),
        [a] => a.to_string(),
        [a, b, ..] => {
            let step = b.wrapping_sub(*a);
            if *b > *a && ids.windows(2).all(|w| w[1].wrapping_sub(w[0]) == step) {
                let last = ids[ids.len() - 1];
                if step == 1 {
                    format!("{a}..={last}")
                } else {
                    format!("{a}..={last} step {step}")
                }
            } else {
                ranges(ids)
            }
        }
    }
}

/// "0-3,7,9-12" (ids ascending).
pub fn ranges(ids: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

/// A scheduler variable as a count or index; unset or blank is `None`.
fn env_num(get: &dyn Fn(&str) -> Option<String>, name: &str) -> Result<Option<usize>, ShardError> {
    match get(name) {
        None => Ok(None),
        Some(v) if v.trim().is_empty() => Ok(None),
        Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| {
            ShardError(format!(
                "{name}: value '{v}': expected a non-negative integer"
            ))
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_ids() {
        let n = 23;
        let mut seen = vec![0; n];
        for k in 1..=4 {
            for id in Shard::new(k, 4).unwrap().ids(n) {
                seen[id] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        assert_eq!(Shard::new(2, 4).unwrap().ids(10), vec![1, 5, 9]);
        assert_eq!(Shard::new(4, 4).unwrap().ids(3), Vec::<usize>::new());
    }

    #[test]
    fn parse_is_one_based() {
        assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
        for bad in ["0/4", "5/4", "1/0", "a/4", "3", "-1/4"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn compact_ids_forms() {
        assert_eq!(compact_ids(&[0, 1, 2, 3]), "0..=3");
        assert_eq!(compact_ids(&[1, 5, 9]), "1..=9 step 4");
        assert_eq!(compact_ids(&[0, 1, 2, 7, 9, 10]), "0-2,7,9-10");
        assert_eq!(compact_ids(&[4]), "4");
        assert_eq!(compact_ids(&[]), "");
    }
}
