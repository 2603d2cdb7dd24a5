//! Partial evaluation: numbers known at generation time are folded, everything else becomes
//! Rust source text. Running an algorithm on [`Sym`] values emits its straight-line code with
//! the constants folded in and the known zeros skipped.
//!
//! A [`Sym`] can also carry forward-mode derivative lanes (one [`Expr`] per seeded direction):
//! the algorithm then emits its derivative code too, with every lane that is known to be zero
//! (a joint that does not move a body, a factor that does not depend on the seed) skipped.
//! Each lane is computed as the run-time dual numbers of `hmpc_core::scalar::Dual` would
//! (`(a b)' = a' b + a b'`, `sin' = a' cos`, …, in that order), so the values are the same;
//! only operations on exact zeros are left out.

use std::collections::{HashMap, HashSet};
use std::fmt::Write;
use std::ops::{Add, Mul, Neg, Sub};

/// Operator precedence of an expression's outermost operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Prec {
    /// `a + b`, `a - b`.
    Sum,
    /// `a * b`.
    Product,
    /// A name, a call, or a parenthesised expression.
    Atom,
}

/// A scalar during generation: a known number, or (the negation of) a Rust expression.
#[derive(Clone, Debug)]
pub enum Expr {
    /// Known at generation time.
    Num(f64),
    /// Known only at run time: `text` (negated when `neg`), of scalar type `S`.
    Code {
        /// Rust expression text, without the sign.
        text: String,
        /// Outermost operation of `text`.
        prec: Prec,
        /// Whether the value is `-text`.
        neg: bool,
    },
}

/// A sum of known numbers that cancels to below this fraction of its larger term is round-off,
/// and is taken as an exact zero (the `cos 45° · a − sin 45° · a` of a rotated unit axis).
/// The test is relative to the terms, so a small constant (a tiny robot's inertia) stays.
const CANCELLATION: f64 = 1e-14;
/// Numbers within this (relative) distance of ±1 are taken as ±1: products of rotation
/// entries like `√½ · √2`; a `scale(1.0000000000000002)` would cost a multiply for nothing.
const NEAR_ONE: f64 = 1e-14;

fn snap_one(x: f64) -> f64 {
    if (x - 1.0).abs() < NEAR_ONE {
        1.0
    } else if (x + 1.0).abs() < NEAR_ONE {
        -1.0
    } else {
        x
    }
}

/// `a + b` with round-off cancellation made exact (see [`CANCELLATION`]).
fn known_sum(a: f64, b: f64) -> Expr {
    let sum = a + b;
    if sum.abs() <= CANCELLATION * a.abs().max(b.abs()) {
        Expr::Num(0.0)
    } else {
        Expr::num(sum)
    }
}

/// A Rust `f64` expression that reads back to exactly `x` (`f64::INFINITY` and the like for
/// the non-finite values, which have no literal).
pub fn literal(x: f64) -> String {
    if x.is_nan() {
        return "f64::NAN".to_string();
    }
    if x.is_infinite() {
        return if x > 0.0 {
            "f64::INFINITY"
        } else {
            "f64::NEG_INFINITY"
        }
        .to_string();
    }
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') {
        s
    } else {
        format!("{s}.0")
    }
}

impl Expr {
    /// A known number. Small ones are kept: a tiny constant (the inertia of a small robot) is
    /// physics, not round-off. Only values next to ±1 are rounded (within 1e-14); round-off
    /// zeros come from cancelling sums (below 1e-14 of their terms) and from rotations, which are
    /// snapped where they are built (`geom::rpy`, `geom::axis_rotation`).
    pub fn num(x: f64) -> Self {
        Expr::Num(snap_one(x))
    }

    /// A run-time variable called `name`.
    pub fn var(name: &str) -> Self {
        Expr::Code {
            text: name.to_string(),
            prec: Prec::Atom,
            neg: false,
        }
    }

    /// Whether this is the known number zero.
    pub fn is_zero(&self) -> bool {
        matches!(self, Expr::Num(x) if *x == 0.0)
    }

    fn abs_code(&self) -> Expr {
        match self {
            Expr::Code { text, prec, .. } => Expr::Code {
                text: text.clone(),
                prec: *prec,
                neg: false,
            },
            Expr::Num(x) => Expr::Num(x.abs()),
        }
    }

    fn is_neg(&self) -> bool {
        matches!(self, Expr::Code { neg: true, .. })
    }

    /// The expression without its sign, parenthesised if its precedence is below `min`.
    fn wrapped(&self, min: Prec) -> String {
        match self {
            Expr::Num(x) => format!("S::from_f64({})", literal(*x)),
            Expr::Code { text, prec, .. } => {
                if *prec < min {
                    format!("({text})")
                } else {
                    text.clone()
                }
            }
        }
    }

    /// Full Rust text, including the sign.
    pub fn render(&self) -> String {
        match self {
            Expr::Num(x) if *x == 0.0 => "S::zero()".to_string(),
            Expr::Num(x) if *x == 1.0 => "S::one()".to_string(),
            Expr::Num(x) => format!("S::from_f64({})", literal(*x)),
            Expr::Code {
                neg: false, text, ..
            } => text.clone(),
            Expr::Code { neg: true, .. } => format!("-{}", self.wrapped(Prec::Atom)),
        }
    }

    fn code(text: String, prec: Prec, neg: bool) -> Expr {
        Expr::Code { text, prec, neg }
    }

    /// `cos` of this value.
    pub fn cos(&self) -> Expr {
        match self {
            Expr::Num(x) => Expr::num(x.cos()),
            _ => Expr::code(format!("{}.cos()", self.render_atom()), Prec::Atom, false),
        }
    }

    /// `sin` of this value.
    pub fn sin(&self) -> Expr {
        match self {
            Expr::Num(x) => Expr::num(x.sin()),
            _ => Expr::code(format!("{}.sin()", self.render_atom()), Prec::Atom, false),
        }
    }

    fn render_atom(&self) -> String {
        let r = self.render();
        match self {
            Expr::Code {
                prec: Prec::Atom,
                neg: false,
                ..
            } => r,
            _ => format!("({r})"),
        }
    }
}

impl Add for &Expr {
    type Output = Expr;
    fn add(self, rhs: &Expr) -> Expr {
        match (self, rhs) {
            (Expr::Num(a), Expr::Num(b)) => known_sum(*a, *b),
            (Expr::Num(a), b) if *a == 0.0 => b.clone(),
            (a, Expr::Num(b)) if *b == 0.0 => a.clone(),
            (a, b) if b.is_neg() => a - &b.abs_code(),
            (a, b) if a.is_neg() => b - &a.abs_code(),
            (Expr::Num(a), b) if *a < 0.0 => b - &Expr::Num(-a),
            (a, Expr::Num(b)) if *b < 0.0 => a - &Expr::Num(-b),
            (Expr::Num(_), b) => b + self,
            (a, b) => Expr::code(
                format!("{} + {}", a.wrapped(Prec::Sum), b.wrapped(Prec::Product)),
                Prec::Sum,
                false,
            ),
        }
    }
}

impl Sub for &Expr {
    type Output = Expr;
    fn sub(self, rhs: &Expr) -> Expr {
        match (self, rhs) {
            (Expr::Num(a), Expr::Num(b)) => known_sum(*a, -b),
            (a, Expr::Num(b)) if *b == 0.0 => a.clone(),
            (Expr::Num(a), b) if *a == 0.0 => -b,
            (a, b) if b.is_neg() => a + &b.abs_code(),
            (a, b) if a.is_neg() => -&(&a.abs_code() + b),
            (a, Expr::Num(b)) if *b < 0.0 => a + &Expr::Num(-b),
            (a, b) => Expr::code(
                format!("{} - {}", a.wrapped(Prec::Sum), b.wrapped(Prec::Product)),
                Prec::Sum,
                false,
            ),
        }
    }
}

impl Mul for &Expr {
    type Output = Expr;
    fn mul(self, rhs: &Expr) -> Expr {
        match (self, rhs) {
            (Expr::Num(a), Expr::Num(b)) => Expr::num(a * b),
            (Expr::Num(a), b) | (b, Expr::Num(a)) => {
                if *a == 0.0 {
                    Expr::Num(0.0)
                } else if *a == 1.0 {
                    b.clone()
                } else if *a == -1.0 {
                    -b
                } else {
                    let neg = b.is_neg() ^ (*a < 0.0);
                    Expr::code(
                        format!("{}.scale({})", b.wrapped(Prec::Atom), literal(a.abs())),
                        Prec::Atom,
                        neg,
                    )
                }
            }
            (a, b) => Expr::code(
                format!("{} * {}", a.wrapped(Prec::Product), b.wrapped(Prec::Atom)),
                Prec::Product,
                a.is_neg() ^ b.is_neg(),
            ),
        }
    }
}

impl Neg for &Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        match self {
            Expr::Num(x) => Expr::num(-x),
            Expr::Code { text, prec, neg } => Expr::code(text.clone(), *prec, !neg),
        }
    }
}

/// A value during generation: an [`Expr`] and, where derivatives are generated, one [`Expr`]
/// per derivative direction (none stored means all zero).
#[derive(Clone, Debug)]
pub struct Sym {
    value: Expr,
    lanes: Vec<Expr>,
}

impl Sym {
    /// A known number (no derivatives).
    pub fn num(x: f64) -> Self {
        Expr::num(x).into()
    }

    /// A run-time variable called `name` (no derivatives).
    pub fn var(name: &str) -> Self {
        Expr::var(name).into()
    }

    /// Whether this is the known number zero with zero derivatives.
    pub fn is_zero(&self) -> bool {
        self.value.is_zero() && self.lanes.iter().all(Expr::is_zero)
    }

    /// The value, when it is known at generation time.
    pub fn as_number(&self) -> Option<f64> {
        match self.value {
            Expr::Num(x) => Some(x),
            Expr::Code { .. } => None,
        }
    }

    /// The value's Rust text.
    pub fn render(&self) -> String {
        self.value.render()
    }

    /// Derivative lane `k` (zero where none is stored).
    pub fn lane(&self, k: usize) -> Expr {
        self.lanes.get(k).cloned().unwrap_or(Expr::Num(0.0))
    }

    fn zip(&self, rhs: &Sym, value: Expr, lane: impl Fn(&Expr, &Expr) -> Expr) -> Sym {
        let n = self.lanes.len().max(rhs.lanes.len());
        Sym {
            value,
            lanes: (0..n).map(|k| lane(&self.lane(k), &rhs.lane(k))).collect(),
        }
    }
}

impl From<Expr> for Sym {
    fn from(value: Expr) -> Self {
        Sym {
            value,
            lanes: Vec::new(),
        }
    }
}

impl Add for &Sym {
    type Output = Sym;
    fn add(self, rhs: &Sym) -> Sym {
        self.zip(rhs, &self.value + &rhs.value, |a, b| a + b)
    }
}

impl Sub for &Sym {
    type Output = Sym;
    fn sub(self, rhs: &Sym) -> Sym {
        self.zip(rhs, &self.value - &rhs.value, |a, b| a - b)
    }
}

impl Mul for &Sym {
    type Output = Sym;
    // The product rule's lanes are sums.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn mul(self, rhs: &Sym) -> Sym {
        // Dual's order: a' b + a b'.
        let (a, b) = (&self.value, &rhs.value);
        self.zip(rhs, a * b, |da, db| &(da * b) + &(a * db))
    }
}

impl Neg for &Sym {
    type Output = Sym;
    fn neg(self) -> Sym {
        Sym {
            value: -&self.value,
            lanes: self.lanes.iter().map(|l| -l).collect(),
        }
    }
}

/// One line of a generated function body.
enum Line {
    Let {
        name: String,
        expr: String,
    },
    /// `sin` and `cos` of one argument: one `sin_cos()` call when both are used.
    SinCos {
        sin: String,
        cos: String,
        arg: String,
    },
    Stmt(String),
}

/// Collects the `let` bindings and statements of one generated function body.
#[derive(Default)]
pub struct Emitter {
    lines: Vec<Line>,
    names: HashSet<String>,
    by_expr: HashMap<String, String>,
}

impl Emitter {
    /// A new, empty body.
    pub fn new() -> Self {
        Self::default()
    }

    /// Binds `value` (and each of its derivative lanes, as `{name}_d{k}`) to a `let` called
    /// `name` (made unique) unless it is a number or a plain variable; identical expressions
    /// share one binding. The sign stays symbolic.
    pub fn bind(&mut self, name: &str, value: &Sym) -> Sym {
        Sym {
            value: self.bind_expr(name, &value.value),
            lanes: value
                .lanes
                .iter()
                .enumerate()
                .map(|(k, lane)| self.bind_expr(&format!("{name}_d{k}"), lane))
                .collect(),
        }
    }

    fn bind_expr(&mut self, name: &str, value: &Expr) -> Expr {
        match value {
            Expr::Num(_) => value.clone(),
            Expr::Code {
                prec: Prec::Atom,
                text,
                ..
            } if is_identifier(text) => value.clone(),
            Expr::Code { text, neg, .. } => {
                let bound = if let Some(existing) = self.by_expr.get(text) {
                    existing.clone()
                } else {
                    // The binding holds the unsigned value; say so when it is used negated.
                    let unique = if *neg {
                        self.unique(&format!("neg_{name}"))
                    } else {
                        self.unique(name)
                    };
                    self.by_expr.insert(text.clone(), unique.clone());
                    self.lines.push(Line::Let {
                        name: unique.clone(),
                        expr: text.clone(),
                    });
                    unique
                };
                Expr::code(bound, Prec::Atom, *neg)
            }
        }
    }

    /// Binds `sin` and `cos` of `arg` to `let`s called `sin_name` and `cos_name` (made
    /// unique); where both are used they come from one `sin_cos()` call, which shares the
    /// range reduction (and, for duals, the value part) between the two. Derivative lanes
    /// follow the chain rule: `sin' = a' cos`, `cos' = a' (−sin)`.
    pub fn bind_sin_cos(&mut self, sin_name: &str, cos_name: &str, arg: &Sym) -> (Sym, Sym) {
        let (sin, cos) = self.bind_sin_cos_expr(sin_name, cos_name, &arg.value);
        let neg_sin = -&sin;
        let chain = |em: &mut Self, name: &str, slope: &Expr| -> Vec<Expr> {
            let lanes: Vec<Expr> = arg.lanes.iter().map(|a| a * slope).collect();
            lanes
                .iter()
                .enumerate()
                .map(|(k, lane)| em.bind_expr(&format!("{name}_d{k}"), lane))
                .collect()
        };
        let sin_lanes = chain(self, sin_name, &cos);
        let cos_lanes = chain(self, cos_name, &neg_sin);
        (
            Sym {
                value: sin,
                lanes: sin_lanes,
            },
            Sym {
                value: cos,
                lanes: cos_lanes,
            },
        )
    }

    fn bind_sin_cos_expr(&mut self, sin_name: &str, cos_name: &str, arg: &Expr) -> (Expr, Expr) {
        if let Expr::Num(x) = arg {
            return (Expr::num(x.sin()), Expr::num(x.cos()));
        }
        let (sin_text, cos_text) = match (arg.sin(), arg.cos()) {
            (Expr::Code { text: s, .. }, Expr::Code { text: c, .. }) => (s, c),
            (s, c) => return (s, c),
        };
        if let (Some(s), Some(c)) = (self.by_expr.get(&sin_text), self.by_expr.get(&cos_text)) {
            return (Expr::var(s), Expr::var(c));
        }
        let sin = self.unique(sin_name);
        let cos = self.unique(cos_name);
        self.by_expr.insert(sin_text, sin.clone());
        self.by_expr.insert(cos_text, cos.clone());
        self.lines.push(Line::SinCos {
            sin: sin.clone(),
            cos: cos.clone(),
            arg: arg.render_atom(),
        });
        (Expr::var(&sin), Expr::var(&cos))
    }

    /// Introduces a run-time value with a fixed name (e.g. `let q3 = q[3];`).
    pub fn input(&mut self, name: &str, expr: &str) -> Sym {
        self.names.insert(name.to_string());
        self.lines.push(Line::Let {
            name: name.to_string(),
            expr: expr.to_string(),
        });
        Sym::var(name)
    }

    /// [`Self::input`] seeded as derivative direction `lane` of `lanes` (derivative 1 there,
    /// 0 in the others).
    pub fn input_seeded(&mut self, name: &str, expr: &str, lane: usize, lanes: usize) -> Sym {
        let mut value = self.input(name, expr);
        value.lanes = (0..lanes)
            .map(|k| Expr::num(if k == lane { 1.0 } else { 0.0 }))
            .collect();
        value
    }

    /// A statement that is always kept (an output assignment, a return).
    pub fn stmt(&mut self, text: String) {
        self.lines.push(Line::Stmt(text));
    }

    fn unique(&mut self, name: &str) -> String {
        let mut candidate = name.to_string();
        let mut k = 1;
        while self.names.contains(&candidate) {
            k += 1;
            candidate = format!("{name}_{k}");
        }
        self.names.insert(candidate.clone());
        candidate
    }

    /// The body text with every unused binding removed, indented by `indent` spaces.
    pub fn finish(self, indent: usize) -> String {
        let mut live: HashSet<String> = HashSet::new();
        let mut keep = vec![false; self.lines.len()];
        for (k, line) in self.lines.iter().enumerate().rev() {
            match line {
                Line::Stmt(text) => {
                    keep[k] = true;
                    live.extend(identifiers(text));
                }
                Line::Let { name, expr } => {
                    if live.contains(name) {
                        keep[k] = true;
                        live.extend(identifiers(expr));
                    }
                }
                Line::SinCos { sin, cos, arg } => {
                    if live.contains(sin) || live.contains(cos) {
                        keep[k] = true;
                        live.extend(identifiers(arg));
                    }
                }
            }
        }
        let pad = " ".repeat(indent);
        let mut out = String::new();
        for (line, kept) in self.lines.iter().zip(keep) {
            if !kept {
                continue;
            }
            match line {
                Line::Let { name, expr } => {
                    let _ = writeln!(out, "{pad}let {name} = {expr};");
                }
                Line::SinCos { sin, cos, arg } => match (live.contains(sin), live.contains(cos)) {
                    (true, true) => {
                        let _ = writeln!(out, "{pad}let ({sin}, {cos}) = {arg}.sin_cos();");
                    }
                    (true, false) => {
                        let _ = writeln!(out, "{pad}let {sin} = {arg}.sin();");
                    }
                    _ => {
                        let _ = writeln!(out, "{pad}let {cos} = {arg}.cos();");
                    }
                },
                Line::Stmt(text) => {
                    let _ = writeln!(out, "{pad}{text}");
                }
            }
        }
        out
    }
}

fn is_identifier(text: &str) -> bool {
    !text.is_empty() && text.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn identifiers(text: &str) -> impl Iterator<Item = String> + '_ {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|t| !t.is_empty())
        .map(str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folds_constants_and_zeros() {
        let x = Sym::var("x");
        let zero = Sym::num(0.0);
        let two = Sym::num(2.0);
        assert!((&x * &zero).is_zero());
        assert!((&Expr::var("x") * &Expr::num(0.0)).is_zero());
        assert_eq!((&(&x * &two) + &zero).render(), "x.scale(2.0)");
        assert_eq!((&x - &(-&x)).render(), "x + x");
        assert_eq!((&(-&x) * &(-&x)).render(), "x * x");
        assert_eq!((&two * &Sym::num(3.0)).render(), "S::from_f64(6.0)");
        // Small constants are physics (a tiny robot's inertia), never rounded to zero.
        assert_eq!(Sym::num(5e-15).render(), "S::from_f64(5e-15)");
        assert!(!Sym::num(5e-15).is_zero());
        assert_eq!(literal(f64::NEG_INFINITY), "f64::NEG_INFINITY");
        assert_eq!(literal(3.0), "3.0");
    }

    #[test]
    fn unused_bindings_are_removed() {
        let mut em = Emitter::new();
        let q = em.input("q0", "q[0]");
        let used = em.bind("a", &(&q * &q));
        let _unused = em.bind("b", &(&q + &q));
        em.stmt(format!("out[0] = {};", used.render()));
        let text = em.finish(0);
        assert!(text.contains("let a = q0 * q0;"));
        assert!(!text.contains("let b"));
    }

    #[test]
    fn lanes_follow_the_product_rule_and_skip_zeros() {
        let mut em = Emitter::new();
        let x = em.input_seeded("x", "q[0]", 0, 2);
        let c = em.input("c", "qd[0]");
        let (s, _) = em.bind_sin_cos("s", "co", &x);
        let y = em.bind("y", &(&(&s * &c) * &x));
        assert_eq!(y.lane(0).render(), "y_d0");
        assert!(y.lane(1).is_zero());
        em.stmt(format!("out = {};", y.lane(0).render()));
        let text = em.finish(0);
        assert!(text.contains("let y_d0 = co * c * x + s * c;"), "{text}");
        assert!(!text.contains("_d1"), "{text}");
    }
}
