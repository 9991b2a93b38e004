//! Attribute values: numbers, booleans, angles in the compiler's unit, vectors and scalars with
//! defaults, each refused with an error naming the element when malformed.

use super::*;

impl<'e> Builder<'e> {
    pub(super) fn numbers(&self, a: &Attr, el: &str, count: usize) -> Result<Vec<f64>> {
        let v = self.numbers_any(a, el)?;
        if v.len() != count {
            let n = v.len();
            return Err(self.err(
                a.at,
                el,
                format!("{}=\"{}\" has {n} number{}, expected {count}", a.name, a.value, if n == 1 { "" } else { "s" }),
                format!("write {count} numbers separated by spaces"),
            ));
        }
        Ok(v)
    }

    pub(super) fn numbers_any(&self, a: &Attr, el: &str) -> Result<Vec<f64>> {
        let mut v = Vec::new();
        for t in a.value.split_whitespace() {
            match t.parse::<f64>() {
                Ok(x) if x.is_finite() => v.push(x),
                Ok(_) => {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("{}=\"{}\" contains {t}: not a finite number", a.name, a.value),
                        "write finite numbers",
                    ))
                }
                Err(_) => {
                    return Err(self.err(
                        a.at,
                        el,
                        format!("{}=\"{}\": \"{t}\" is not a number", a.name, a.value),
                        "write numbers separated by spaces, e.g. \"0 0 1\"",
                    ))
                }
            }
        }
        Ok(v)
    }

    pub(super) fn number(&self, a: &Attr, el: &str) -> Result<f64> {
        Ok(self.numbers(a, el, 1)?[0])
    }

    pub(super) fn boolean(&self, a: &Attr, el: &str) -> Result<bool> {
        match a.value.as_str() {
            "true" => Ok(true),
            "false" => Ok(false),
            _ => Err(self.err(
                a.at,
                el,
                format!("{}=\"{}\" is not true or false", a.name, a.value),
                format!("write {}=\"true\" or \"false\"", a.name),
            )),
        }
    }

    /// `limited`-style attribute: Some(true/false), or None for "auto" / absent.
    pub(super) fn tristate(&self, a: Option<&Attr>, el: &str) -> Result<Option<bool>> {
        match a {
            None => Ok(None),
            Some(a) if a.value == "auto" => Ok(None),
            Some(a) => self.boolean(a, el).map(Some),
        }
    }

    pub(super) fn angle(&self, v: f64) -> f64 {
        if self.degrees {
            v * PI / 180.0
        } else {
            v
        }
    }

    pub(super) fn vector(&self, item: Item<'e>, name: &str, el: &str, default: Vector3<f64>) -> Result<Vector3<f64>> {
        match self.get(item, name) {
            Some(a) => Ok(Vector3::from_column_slice(&self.numbers(a, el, 3)?)),
            None => Ok(default),
        }
    }

    pub(super) fn scalar(&self, item: Item<'e>, name: &str, el: &str, default: f64) -> Result<f64> {
        match self.get(item, name) {
            Some(a) => self.number(a, el),
            None => Ok(default),
        }
    }
}
