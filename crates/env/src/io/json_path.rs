//! Walking a `serde_json::Value` with the path of every node at hand, so that
//! a schema error names the exact key and array index (`objects[3].heading`).

use serde_json::Value;

use crate::error::{Error, Result};

/// A JSON value and where it sits in the document.
#[derive(Clone)]
pub(crate) struct Node<'a> {
    pub value: &'a Value,
    pub path: String,
    file: &'a str,
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

impl<'a> Node<'a> {
    /// The document root; `file` names it in errors.
    pub fn root(value: &'a Value, file: &'a str) -> Self {
        Node {
            value,
            path: String::new(),
            file,
        }
    }

    /// An error about this node.
    pub fn error(&self, detail: impl Into<String>) -> Error {
        let field = if self.path.is_empty() {
            "(document)"
        } else {
            &self.path
        };
        Error::schema(self.file, 0, field, detail)
    }

    fn wrong_type(&self, expected: &str) -> Error {
        self.error(format!("expected {expected}, found {}", kind(self.value)))
    }

    fn child(&self, value: &'a Value, key: &str) -> Node<'a> {
        let path = if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        };
        Node {
            value,
            path,
            file: self.file,
        }
    }

    /// The member `key`, or `None` when absent (or null).
    pub fn opt(&self, key: &str) -> Result<Option<Node<'a>>> {
        let obj = self
            .value
            .as_object()
            .ok_or_else(|| self.wrong_type("an object"))?;
        Ok(obj
            .get(key)
            .filter(|v| !v.is_null())
            .map(|v| self.child(v, key)))
    }

    /// The member `key`; an error naming the key when it is absent.
    pub fn get(&self, key: &str) -> Result<Node<'a>> {
        let here = if self.path.is_empty() {
            "the document"
        } else {
            &self.path
        };
        self.opt(key)?.ok_or_else(|| {
            self.child(self.value, key)
                .error(format!("missing key `{key}` in {here}"))
        })
    }

    /// The elements of an array.
    pub fn items(&self) -> Result<Vec<Node<'a>>> {
        let arr = self
            .value
            .as_array()
            .ok_or_else(|| self.wrong_type("an array"))?;
        Ok(arr
            .iter()
            .enumerate()
            .map(|(i, v)| Node {
                value: v,
                path: format!("{}[{i}]", self.path),
                file: self.file,
            })
            .collect())
    }

    /// The members of an object, in document order.
    pub fn members(&self) -> Result<Vec<(&'a str, Node<'a>)>> {
        let obj = self
            .value
            .as_object()
            .ok_or_else(|| self.wrong_type("an object"))?;
        Ok(obj
            .iter()
            .map(|(k, v)| (k.as_str(), self.child(v, k)))
            .collect())
    }

    /// A number.
    pub fn f64(&self) -> Result<f64> {
        self.value
            .as_f64()
            .ok_or_else(|| self.wrong_type("a number"))
    }

    /// An integer (a JSON number with no fractional part).
    pub fn i64(&self) -> Result<i64> {
        if let Some(i) = self.value.as_i64() {
            return Ok(i);
        }
        match self.value.as_f64() {
            Some(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(f as i64),
            _ => Err(self.wrong_type("an integer")),
        }
    }

    /// A non-negative integer usable as an index.
    pub fn usize(&self) -> Result<usize> {
        let i = self.i64()?;
        usize::try_from(i).map_err(|_| self.error(format!("{i} is negative")))
    }

    /// A boolean (0 / 1 integers are accepted, as some converters write them).
    pub fn bool(&self) -> Result<bool> {
        match self.value {
            Value::Bool(b) => Ok(*b),
            Value::Number(n) if n.as_i64() == Some(0) => Ok(false),
            Value::Number(n) if n.as_i64() == Some(1) => Ok(true),
            _ => Err(self.wrong_type("a boolean")),
        }
    }

    /// A string.
    pub fn str(&self) -> Result<&'a str> {
        self.value
            .as_str()
            .ok_or_else(|| self.wrong_type("a string"))
    }
}
