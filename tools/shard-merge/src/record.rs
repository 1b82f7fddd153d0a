//! The merged output's sidecar: the whole run's, as the shards recorded it, with no `shard`
//! field, the whole shape, the shards' statistics combined and the merge's own command line.
//!
//! Combining is generic over the tools' keys, by what a value is:
//! - a number is summed over the shards (rays, samples, seconds, rows, bytes), except
//! - a key every shard of a run shares by construction ([`PER_RUN`]: thread count, channels,
//!   the bounce count and pilot pass that every shard ran whole) and a rate (a key ending in
//!   `per_second` or `per_second_per_thread`), which keep their value where all shards agree;
//!   rates that differ are averaged over the shards;
//! - any other value is kept where all shards agree, else recorded as the list of the shards'
//!   values in range order (so nothing a shard recorded is lost).
//!
//! Parameters are kept where all shards agree (the job digest says they do, except the
//! per-process ones, `formats::shard::PER_PROCESS_PARAMETERS`), else listed in range order.
//! `statistics.shards` lists each shard's file, range and digest.

use crate::set::ShardSet;
use formats::sidecar::Sidecar;
use serde_json::{Map, Number, Value};

/// Statistics that every shard of one run has the same value of, by construction.
pub const PER_RUN: [&str; 5] = ["threads", "channels", "bounces", "pilot_outputs", "pilot_rays"];

/// The merged sidecar of `set` with `shape` (the whole output's), written by `command` of
/// `created_by` (the merge's provenance).
pub fn merged_sidecar(set: &ShardSet, shape: [usize; 2], command: Vec<String>, created_by: String) -> Sidecar {
    let first = &set.shards[0].sidecar;
    let parameters = combine(set, |s| &s.parameters, |_, values| listed(values));
    let mut statistics = combine(set, |s| &s.statistics, combine_statistic);
    let shards: Vec<Value> = set
        .shards
        .iter()
        .map(|s| {
            serde_json::json!({
                "file": s.data.display().to_string(),
                "selection": s.info.selection,
                "start": s.info.start,
                "end": s.info.end,
                "content_hash": s.info.content_hash,
            })
        })
        .collect();
    statistics.insert("shards".into(), Value::Array(shards));
    Sidecar { shape: Some(shape), parameters, statistics, shard: None, command, created_by, ..first.clone() }
}

/// The union of every shard's map (`field`), each key's values (in range order, from the
/// shards that have it) combined by `combine_values`.
fn combine(
    set: &ShardSet,
    field: impl Fn(&Sidecar) -> &Map<String, Value>,
    combine_values: impl Fn(&str, &[&Value]) -> Value,
) -> Map<String, Value> {
    let mut keys: Vec<&String> = set.shards.iter().flat_map(|s| field(&s.sidecar).keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|key| {
            let values: Vec<&Value> = set.shards.iter().filter_map(|s| field(&s.sidecar).get(key)).collect();
            (key.clone(), combine_values(key, &values))
        })
        .collect()
}

/// The one value all agree on, else the list of them.
fn listed(values: &[&Value]) -> Value {
    if values.windows(2).all(|w| w[0] == w[1]) {
        values[0].clone()
    } else {
        Value::Array(values.iter().map(|v| (*v).clone()).collect())
    }
}

fn combine_statistic(key: &str, values: &[&Value]) -> Value {
    let numbers: Option<Vec<&Number>> = values.iter().map(|v| v.as_number()).collect();
    let Some(numbers) = numbers else { return listed(values) };
    let rate = key.ends_with("per_second") || key.ends_with("per_second_per_thread");
    if PER_RUN.contains(&key) || rate {
        if values.windows(2).all(|w| w[0] == w[1]) {
            return values[0].clone();
        }
        if PER_RUN.contains(&key) {
            return listed(values);
        }
        let mean = numbers.iter().filter_map(|n| n.as_f64()).sum::<f64>() / numbers.len() as f64;
        return Number::from_f64(mean).map_or(Value::Null, Value::Number);
    }
    sum(&numbers)
}

/// Integers sum as integers (exactly); anything else as f64.
fn sum(numbers: &[&Number]) -> Value {
    let integers: Option<Vec<u64>> = numbers.iter().map(|n| n.as_u64()).collect();
    if let Some(total) = integers.and_then(|xs| xs.into_iter().try_fold(0u64, |a, x| a.checked_add(x))) {
        return Value::from(total);
    }
    let total: f64 = numbers.iter().filter_map(|n| n.as_f64()).sum();
    Number::from_f64(total).map_or(Value::Null, Value::Number)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn statistics_sum_counts_keep_per_run_values_and_list_what_differs() {
        let a = [json!(3), json!(4)];
        assert_eq!(combine_statistic("rays_traced", &[&a[0], &a[1]]), json!(7));
        assert_eq!(combine_statistic("seconds", &[&json!(0.5), &json!(0.25)]), json!(0.75));
        assert_eq!(combine_statistic("threads", &[&json!(2), &json!(2)]), json!(2));
        assert_eq!(combine_statistic("threads", &[&json!(1), &json!(2)]), json!([1, 2]));
        assert_eq!(combine_statistic("rays_per_second", &[&json!(1.0), &json!(3.0)]), json!(2.0));
        assert_eq!(combine_statistic("fractions", &[&json!([0.5]), &json!([0.5])]), json!([0.5]));
        assert_eq!(combine_statistic("fractions", &[&json!([0.5]), &json!([0.25])]), json!([[0.5], [0.25]]));
    }
}
