//! Dotted keys into a case file's TOML document (`thermal.time_step`, `material.0.young_modulus`:
//! a number indexes an array of tables): the study's overrides set and remove values by them.

use toml::{Table, Value};

/// The value at `key`, if the document has it.
pub fn get<'a>(doc: &'a Table, key: &str) -> Option<&'a Value> {
    let mut parts = key.split('.');
    let mut at = doc.get(parts.next()?)?;
    for p in parts {
        at = match at {
            Value::Table(t) => t.get(p)?,
            Value::Array(a) => a.get(p.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(at)
}

/// Sets `key` to `value`, creating the tables on its way; an array index must exist.
pub fn set(doc: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("'{key}' is not a dotted key"));
    }
    let (last, path) = parts.split_last().expect("split gives one part at least");
    let mut at: &mut Value = doc
        .entry(path.first().copied().unwrap_or(last).to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    if path.is_empty() {
        *at = value;
        return Ok(());
    }
    for p in &path[1..] {
        at = step_into(at, p, key)?;
    }
    match at {
        Value::Table(t) => {
            t.insert(last.to_string(), value);
            Ok(())
        }
        Value::Array(a) => {
            let slot = index(a, last, key)?;
            *slot = value;
            Ok(())
        }
        _ => Err(format!("'{key}': '{}' is not a table", path.join("."))),
    }
}

/// Removes `key`; fails when the document does not have it (a misspelt key).
pub fn remove(doc: &mut Table, key: &str) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().expect("split gives one part at least");
    let missing = || format!("'{key}' is not in the case");
    if path.is_empty() {
        return doc.remove(*last).map(|_| ()).ok_or_else(missing);
    }
    let mut at = doc.get_mut(path[0]).ok_or_else(missing)?;
    for p in &path[1..] {
        at = match at {
            Value::Table(t) => t.get_mut(*p).ok_or_else(missing)?,
            Value::Array(a) => a
                .get_mut(p.parse::<usize>().map_err(|_| missing())?)
                .ok_or_else(missing)?,
            _ => return Err(missing()),
        };
    }
    match at {
        Value::Table(t) => t.remove(*last).map(|_| ()).ok_or_else(missing),
        _ => Err(missing()),
    }
}

fn step_into<'a>(at: &'a mut Value, p: &str, key: &str) -> Result<&'a mut Value, String> {
    match at {
        Value::Table(t) => Ok(t
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(Table::new()))),
        Value::Array(a) => index(a, p, key),
        _ => Err(format!("'{key}': '{p}' is under a value, not a table")),
    }
}

fn index<'a>(a: &'a mut [Value], p: &str, key: &str) -> Result<&'a mut Value, String> {
    let n = a.len();
    let i: usize = p
        .parse()
        .map_err(|_| format!("'{key}': '{p}' must be an index into an array of {n}"))?;
    a.get_mut(i)
        .ok_or_else(|| format!("'{key}': index {i} is beyond the array's {n} entries"))
}

/// Whether two values are the same setting (integers and floats compare as numbers).
pub fn same(a: &Value, b: &Value) -> bool {
    let num = |v: &Value| match v {
        Value::Integer(i) => Some(*i as f64),
        Value::Float(f) => Some(*f),
        _ => None,
    };
    match (num(a), num(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> Table {
        toml::from_str(
            "[thermal]\nscheme = \"explicit\"\n[thermal.adaptive]\ntolerance = 0.1\n\
             [[material]]\ndensity = 1.0\n[[material]]\ndensity = 2.0\n",
        )
        .unwrap()
    }

    #[test]
    fn set_get_remove() {
        let mut d = doc();
        set(&mut d, "thermal.time_step", Value::Float(2.0)).unwrap();
        assert_eq!(get(&d, "thermal.time_step"), Some(&Value::Float(2.0)));
        set(&mut d, "material.1.density", Value::Float(3.0)).unwrap();
        assert_eq!(get(&d, "material.1.density"), Some(&Value::Float(3.0)));
        assert_eq!(get(&d, "material.0.density"), Some(&Value::Float(1.0)));
        set(&mut d, "mechanics.damping", Value::Float(0.5)).unwrap();
        assert_eq!(get(&d, "mechanics.damping"), Some(&Value::Float(0.5)));
        remove(&mut d, "thermal.adaptive").unwrap();
        assert!(get(&d, "thermal.adaptive").is_none());
        assert!(remove(&mut d, "thermal.adaptive")
            .unwrap_err()
            .contains("not in the case"));
        assert!(set(&mut d, "material.5.density", Value::Float(1.0))
            .unwrap_err()
            .contains("beyond"));
        assert!(set(&mut d, "thermal.scheme.x", Value::Float(1.0)).is_err());
        assert!(set(&mut d, "thermal..x", Value::Float(1.0)).is_err());
    }

    #[test]
    fn numbers_compare_by_value() {
        assert!(same(&Value::Integer(2), &Value::Float(2.0)));
        assert!(!same(&Value::Integer(2), &Value::Float(2.5)));
        assert!(same(&Value::String("a".into()), &Value::String("a".into())));
    }
}
