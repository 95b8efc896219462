//! Arithmetic expressions of named variables, as OpenSim writes them for an
//! `ExpressionBasedCoordinateForce` (`-2.44*exp(5.05*(q-1.81))-1.0*qdot`): parsed once,
//! evaluated generic over [`Real`] so their derivatives are exact.
//!
//! The syntax is OpenSim's expression language's: numbers (`2`, `0.5`, `.5`, `1e-3`), the
//! variables named at parse time, `+ - * / ^` (`^` binds tightest and to the right, so
//! `-q^2` is `-(q^2)` and `2^3^2` is `2^9`), parentheses, and the functions `sqrt exp log sin
//! cos tan asin acos atan sinh cosh tanh abs square cube recip step` of one argument
//! (`step(x)`: 0 for x < 0, else 1) and `min max` of two. Anything else is an error that says
//! where.

use crate::scalar::Real;

#[derive(Clone, Debug, PartialEq)]
pub struct Expression {
    node: Node,
}

#[derive(Clone, Debug, PartialEq)]
enum Node {
    Number(f64),
    Variable(usize),
    Neg(Box<Node>),
    Binary(char, Box<Node>, Box<Node>),
    Call(Function, Vec<Node>),
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Function {
    Sqrt,
    Exp,
    Log,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Abs,
    Square,
    Cube,
    Recip,
    Step,
    Min,
    Max,
}

const FUNCTIONS: [(&str, Function, usize); 19] = [
    ("sqrt", Function::Sqrt, 1),
    ("exp", Function::Exp, 1),
    ("log", Function::Log, 1),
    ("sin", Function::Sin, 1),
    ("cos", Function::Cos, 1),
    ("tan", Function::Tan, 1),
    ("asin", Function::Asin, 1),
    ("acos", Function::Acos, 1),
    ("atan", Function::Atan, 1),
    ("sinh", Function::Sinh, 1),
    ("cosh", Function::Cosh, 1),
    ("tanh", Function::Tanh, 1),
    ("abs", Function::Abs, 1),
    ("square", Function::Square, 1),
    ("cube", Function::Cube, 1),
    ("recip", Function::Recip, 1),
    ("step", Function::Step, 1),
    ("min", Function::Min, 2),
    ("max", Function::Max, 2),
];

struct Parser<'a> {
    text: &'a [u8],
    pos: usize,
    variables: &'a [&'a str],
}

impl Expression {
    /// Parse `text` whose variables are `variables` (evaluated in that order). Errors say what
    /// was found and expected, and at which character (1-based).
    pub fn parse(text: &str, variables: &[&str]) -> Result<Expression, String> {
        let mut p = Parser { text: text.as_bytes(), pos: 0, variables };
        p.skip_space();
        if p.pos == p.text.len() {
            return Err("the expression is empty".into());
        }
        let node = p.sum()?;
        p.skip_space();
        if p.pos < p.text.len() {
            return Err(p.error(&format!("unexpected '{}'", p.rest_char())));
        }
        Ok(Expression { node })
    }

    /// The value with `vars` in the order given to [`Expression::parse`].
    pub fn eval<T: Real>(&self, vars: &[T]) -> T {
        eval(&self.node, vars)
    }
}

fn eval<T: Real>(n: &Node, vars: &[T]) -> T {
    match n {
        Node::Number(v) => T::cst(*v),
        Node::Variable(i) => vars[*i],
        Node::Neg(a) => -eval(a, vars),
        Node::Binary(op, a, b) => {
            let x = eval(a, vars);
            match (op, b.as_ref()) {
                // A constant exponent: powers of negative bases stay defined.
                ('^', b) if !has_variables(b) => {
                    let p: f64 = eval(b, &[]);
                    if p.fract() == 0.0 && p.abs() <= 64.0 {
                        x.powi(p as i32)
                    } else {
                        x.powf(p)
                    }
                }
                ('^', b) => (x.ln() * eval(b, vars)).exp(),
                ('+', b) => x + eval(b, vars),
                ('-', b) => x - eval(b, vars),
                ('*', b) => x * eval(b, vars),
                (_, b) => x / eval(b, vars),
            }
        }
        Node::Call(f, args) => {
            let x = eval(&args[0], vars);
            match f {
                Function::Sqrt => x.sqrt(),
                Function::Exp => x.exp(),
                Function::Log => x.ln(),
                Function::Sin => x.sin(),
                Function::Cos => x.cos(),
                Function::Tan => x.tan(),
                Function::Asin => x.asin(),
                Function::Acos => x.acos(),
                Function::Atan => x.atan(),
                Function::Sinh => (x.exp() - (-x).exp()) * 0.5,
                Function::Cosh => (x.exp() + (-x).exp()) * 0.5,
                Function::Tanh => x.tanh(),
                Function::Abs => x.abs(),
                Function::Square => x * x,
                Function::Cube => x * x * x,
                Function::Recip => x.recip(),
                Function::Step => T::cst(if x.re() < 0.0 { 0.0 } else { 1.0 }),
                Function::Min => x.min_re(eval(&args[1], vars)),
                Function::Max => x.max_re(eval(&args[1], vars)),
            }
        }
    }
}

fn has_variables(n: &Node) -> bool {
    match n {
        Node::Number(_) => false,
        Node::Variable(_) => true,
        Node::Neg(a) => has_variables(a),
        Node::Binary(_, a, b) => has_variables(a) || has_variables(b),
        Node::Call(_, args) => args.iter().any(has_variables),
    }
}

impl Parser<'_> {
    fn error(&self, what: &str) -> String {
        format!("{what} at character {} of the expression", self.pos + 1)
    }

    fn rest_char(&self) -> char {
        std::str::from_utf8(&self.text[self.pos..]).ok().and_then(|s| s.chars().next()).unwrap_or('?')
    }

    fn skip_space(&mut self) {
        while self.pos < self.text.len() && self.text[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_space();
        self.text.get(self.pos).copied()
    }

    fn sum(&mut self) -> Result<Node, String> {
        self.left_associative(b"+-", Self::product)
    }

    fn product(&mut self) -> Result<Node, String> {
        self.left_associative(b"*/", Self::unary)
    }

    /// `operand (op operand)*` for the operators `ops`, grouped from the left.
    fn left_associative(&mut self, ops: &[u8], operand: fn(&mut Self) -> Result<Node, String>) -> Result<Node, String> {
        let mut left = operand(self)?;
        while let Some(op) = self.peek().filter(|c| ops.contains(c)) {
            self.pos += 1;
            left = Node::Binary(op as char, Box::new(left), Box::new(operand(self)?));
        }
        Ok(left)
    }

    fn unary(&mut self) -> Result<Node, String> {
        match self.peek() {
            Some(b'-') => {
                self.pos += 1;
                Ok(Node::Neg(Box::new(self.unary()?)))
            }
            Some(b'+') => {
                self.pos += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Node, String> {
        let base = self.primary()?;
        if self.peek() == Some(b'^') {
            self.pos += 1;
            // Right-associative; the exponent may carry its own sign.
            return Ok(Node::Binary('^', Box::new(base), Box::new(self.unary()?)));
        }
        Ok(base)
    }

    fn primary(&mut self) -> Result<Node, String> {
        match self.peek() {
            None => Err(self.error("the expression ends where a number, variable or '(' was expected")),
            Some(b'(') => {
                self.pos += 1;
                let inner = self.sum()?;
                self.expect(b')')?;
                Ok(inner)
            }
            Some(c) if c.is_ascii_digit() || c == b'.' => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let start = self.pos;
                while self.pos < self.text.len() && (self.text[self.pos].is_ascii_alphanumeric() || self.text[self.pos] == b'_') {
                    self.pos += 1;
                }
                let name = std::str::from_utf8(&self.text[start..self.pos]).expect("ASCII");
                if self.peek() == Some(b'(') {
                    let at = start;
                    let Some(&(_, f, arity)) = FUNCTIONS.iter().find(|(n, _, _)| *n == name) else {
                        let known: Vec<&str> = FUNCTIONS.iter().map(|(n, _, _)| *n).collect();
                        return Err(format!("unknown function '{name}' at character {} of the expression (known: {})", at + 1, known.join(", ")));
                    };
                    self.pos += 1;
                    let mut args = vec![self.sum()?];
                    while self.peek() == Some(b',') {
                        self.pos += 1;
                        args.push(self.sum()?);
                    }
                    self.expect(b')')?;
                    if args.len() != arity {
                        return Err(format!("{name}() takes {arity} argument(s), found {} at character {} of the expression", args.len(), at + 1));
                    }
                    return Ok(Node::Call(f, args));
                }
                match self.variables.iter().position(|v| *v == name) {
                    Some(i) => Ok(Node::Variable(i)),
                    None => Err(format!(
                        "unknown variable '{name}' at character {} of the expression (expected one of: {})",
                        start + 1,
                        self.variables.join(", ")
                    )),
                }
            }
            Some(_) => Err(self.error(&format!("unexpected '{}' where a number, variable or '(' was expected", self.rest_char()))),
        }
    }

    fn number(&mut self) -> Result<Node, String> {
        let start = self.pos;
        let digits = |p: &mut Self| {
            while p.pos < p.text.len() && p.text[p.pos].is_ascii_digit() {
                p.pos += 1;
            }
        };
        digits(self);
        if self.text.get(self.pos) == Some(&b'.') {
            self.pos += 1;
            digits(self);
        }
        if matches!(self.text.get(self.pos), Some(b'e' | b'E')) {
            let save = self.pos;
            self.pos += 1;
            if matches!(self.text.get(self.pos), Some(b'+' | b'-')) {
                self.pos += 1;
            }
            if self.text.get(self.pos).is_some_and(|c| c.is_ascii_digit()) {
                digits(self);
            } else {
                self.pos = save;
            }
        }
        let s = std::str::from_utf8(&self.text[start..self.pos]).expect("ASCII");
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Node::Number(v)),
            _ => Err(format!("'{s}' at character {} of the expression is not a finite number", start + 1)),
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        match self.peek() {
            Some(found) if found == c => {
                self.pos += 1;
                Ok(())
            }
            Some(_) => Err(self.error(&format!("expected '{}', found '{}'", c as char, self.rest_char()))),
            None => Err(self.error(&format!("expected '{}', found the end", c as char))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(text: &str, q: f64, qdot: f64) -> f64 {
        Expression::parse(text, &["q", "qdot"]).unwrap_or_else(|e| panic!("{text}: {e}")).eval(&[q, qdot])
    }

    #[test]
    fn precedence_and_functions() {
        assert_eq!(value("1+2*3", 0.0, 0.0), 7.0);
        assert_eq!(value("-q^2", 3.0, 0.0), -9.0);
        assert_eq!(value("2^3^2", 0.0, 0.0), 512.0);
        assert_eq!(value("2^-1", 0.0, 0.0), 0.5);
        assert_eq!(value("q^-2+q^(1+2)", -2.0, 0.0), 0.25 - 8.0);
        assert_eq!(value("(1+q)/(2*qdot)", 3.0, 0.5), 4.0);
        assert_eq!(value("1e-3*1E2+.5", 0.0, 0.0), 0.6);
        assert_eq!(value("max(q,qdot)-min(q,qdot)", 1.0, 4.0), 3.0);
        assert_eq!(value("step(q)+step(-q)", 0.0, 0.0), 2.0);
        assert_eq!(value("square(q)+cube(q)+recip(q)", 2.0, 0.0), 4.0 + 8.0 + 0.5);
        assert!((value("cosh(q)^2-sinh(q)^2", 0.7, 0.0) - 1.0).abs() < 1e-14);
        assert!((value("q^qdot", 2.0, 0.5) - 2f64.sqrt()).abs() < 1e-15);
        let e = -2.44 * (5.05 * (0.3f64 - 1.81)).exp() + 1.51 * (-11.88 * (0.3f64 + 0.50)).exp() - 1.0 * 0.2;
        assert_eq!(value("-2.44*exp(5.05*(q-1.81))+1.51*exp(-11.88*(q+0.50))-1.0*qdot", 0.3, 0.2), e);
    }

    #[test]
    fn bad_expressions_say_where() {
        let err = |t: &str| Expression::parse(t, &["q", "qdot"]).unwrap_err();
        assert_eq!(err(""), "the expression is empty");
        assert_eq!(err("q+"), "the expression ends where a number, variable or '(' was expected at character 3 of the expression");
        assert_eq!(err("2*x"), "unknown variable 'x' at character 3 of the expression (expected one of: q, qdot)");
        assert!(err("foo(q)").starts_with("unknown function 'foo' at character 1"));
        assert_eq!(err("min(q)"), "min() takes 2 argument(s), found 1 at character 1 of the expression");
        assert_eq!(err("(q"), "expected ')', found the end at character 3 of the expression");
        assert_eq!(err("q q"), "unexpected 'q' at character 3 of the expression");
        assert_eq!(err("1e999"), "'1e999' at character 1 of the expression is not a finite number");
    }
}
