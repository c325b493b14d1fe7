//! The drift check: a new `summary.json` against an expected file that states,
//! per key, the value and its tolerance.
//!
//! ```json
//! { "keys": {
//!     "power_fit.K2":            { "value": 20.2597, "rel": 1e-4 },
//!     "fit.coefficients.alpha1": { "value": 0.8312,  "abs": 0.01 } } }
//! ```
//!
//! Keys are the dotted paths of numbers in the summary (array items by index,
//! `dem.seeds.0.rho_final`). A key passes when
//! `|new − value| ≤ abs + rel·|value|` (a missing `abs` or `rel` is 0); a key
//! missing from the summary, or not a finite number there, is drift.

use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// One expected number and its tolerance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expectation {
    pub value: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub abs: f64,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rel: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// An expected-summary file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expected {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    pub keys: BTreeMap<String, Expectation>,
}

/// The outcome for one key.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyCheck {
    pub key: String,
    pub expected: f64,
    pub actual: Option<f64>,
    pub allowed: f64,
}

impl KeyCheck {
    pub fn passed(&self) -> bool {
        self.actual
            .is_some_and(|a| a.is_finite() && (a - self.expected).abs() <= self.allowed)
    }
}

/// Every number of a JSON document by dotted path.
pub fn flatten(v: &Value) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    flatten_into(v, String::new(), &mut out);
    out
}

fn flatten_into(v: &Value, prefix: String, out: &mut BTreeMap<String, f64>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Number(n) => {
            if let Some(x) = n.as_f64() {
                out.insert(prefix, x);
            }
        }
        Value::Object(m) => m.iter().for_each(|(k, v)| flatten_into(v, join(k), out)),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, v)| flatten_into(v, join(&i.to_string()), out)),
        _ => {}
    }
}

/// Compare `summary` with `expected`, key by key, in key order.
pub fn check(summary: &Value, expected: &Expected) -> Vec<KeyCheck> {
    let actual = flatten(summary);
    expected
        .keys
        .iter()
        .map(|(key, e)| KeyCheck {
            key: key.clone(),
            expected: e.value,
            actual: actual.get(key).copied(),
            allowed: e.abs + e.rel * e.value.abs(),
        })
        .collect()
}

/// A plain-text table of the checks, failures marked.
pub fn table(checks: &[KeyCheck]) -> String {
    let width = checks.iter().map(|c| c.key.len()).max().unwrap_or(3).max(3);
    let mut s = format!(
        "{:width$}  {:>14}  {:>14}  {:>11}  {:>11}  result\n",
        "key", "expected", "actual", "diff", "allowed"
    );
    for c in checks {
        let (actual, diff) = match c.actual {
            Some(a) => (
                format!("{a:.6e}"),
                format!("{:.3e}", (a - c.expected).abs()),
            ),
            None => ("missing".to_string(), "-".to_string()),
        };
        let result = if c.passed() { "ok" } else { "DRIFT" };
        s += &format!(
            "{:width$}  {:>14.6e}  {:>14}  {:>11}  {:>11.3e}  {result}\n",
            c.key, c.expected, actual, diff, c.allowed
        );
    }
    s
}

/// An expected file from a summary: every number for which `tolerance`
/// gives `Some((abs, rel))`, with that tolerance (`None`: the key is not
/// checked). `tolerance` sees the key and all numbers of the summary.
pub fn expected_from_summary(
    summary: &Value,
    tolerance: impl Fn(&str, &BTreeMap<String, f64>) -> Option<(f64, f64)>,
) -> Expected {
    let flat = flatten(summary);
    let keys = flat
        .iter()
        .filter_map(|(key, &value)| {
            let (abs, rel) = tolerance(key, &flat)?;
            Some((key.clone(), Expectation { value, abs, rel }))
        })
        .collect();
    Expected {
        description: None,
        keys,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn summary() -> Value {
        json!({"power_fit": {"K2": 20.26, "n2": 0.236}, "fit": {"coefficients": {"alpha1": 0.83}},
               "dem": {"seeds": [{"rho": 0.9}, {"rho": 0.91}]}, "name": "lead"})
    }

    #[test]
    fn flatten_names_numbers_by_dotted_path() {
        let f = flatten(&summary());
        assert_eq!(f["power_fit.K2"], 20.26);
        assert_eq!(f["dem.seeds.1.rho"], 0.91);
        assert!(!f.contains_key("name"));
        assert_eq!(f.len(), 5);
    }

    #[test]
    fn a_summary_passes_against_itself_and_a_perturbation_is_named() {
        let s = summary();
        let rule = |k: &str, _: &BTreeMap<String, f64>| {
            Some((1e-12, if k.starts_with("fit.") { 1e-3 } else { 1e-6 }))
        };
        let mut expected = expected_from_summary(&s, rule);
        assert!(check(&s, &expected).iter().all(KeyCheck::passed));
        expected
            .keys
            .get_mut("fit.coefficients.alpha1")
            .unwrap()
            .value = 0.85;
        let failed: Vec<_> = check(&s, &expected)
            .into_iter()
            .filter(|c| !c.passed())
            .collect();
        assert_eq!(failed.len(), 1);
        assert_eq!(failed[0].key, "fit.coefficients.alpha1");
        assert!(table(&failed).contains("DRIFT"));
    }

    #[test]
    fn tolerance_is_abs_plus_rel() {
        let e = Expected {
            description: None,
            keys: [(
                "power_fit.K2".to_string(),
                Expectation {
                    value: 20.0,
                    abs: 0.1,
                    rel: 0.01,
                },
            )]
            .into(),
        };
        let at = |k2: f64| check(&json!({"power_fit": {"K2": k2}}), &e)[0].passed();
        assert!(at(20.29) && at(19.71));
        assert!(!at(20.31) && !at(19.69));
    }

    #[test]
    fn missing_or_non_finite_keys_drift() {
        let e = expected_from_summary(&summary(), |k, _| {
            (!k.starts_with("dem.")).then_some((0.0, 1e-6))
        });
        assert!(
            e.keys.keys().all(|k| !k.starts_with("dem.")),
            "unchecked keys are left out"
        );
        let checks = check(&json!({"power_fit": {"K2": 20.26}}), &e);
        assert!(checks.iter().any(|c| c.actual.is_none() && !c.passed()));
        assert!(table(&checks).contains("missing"));
    }
}
