//! LaTeX text for pdflatex: the special characters escaped, every non-ASCII character a macro,
//! so that every `.tex` driftlab writes compiles without Unicode declarations.

use std::fmt::Write as _;

/// `s` as LaTeX text: the special characters escaped and every non-ASCII character as a macro
/// ([`latex_unicode`]), so that pdflatex reads it without Unicode declarations.
pub fn latex_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '\\' => out.push_str("\\textbackslash{}"),
            '_' | '%' | '&' | '#' | '$' | '{' | '}' => {
                out.push('\\');
                out.push(ch);
            }
            '^' => out.push_str("\\textasciicircum{}"),
            '~' => out.push_str("\\~{}"),
            '<' => out.push_str("\\ensuremath{<}"),
            '>' => out.push_str("\\ensuremath{>}"),
            '|' => out.push_str("\\ensuremath{|}"),
            _ => out.push(ch),
        }
    }
    latex_unicode(&out)
}

/// `s` (LaTeX already) with every non-ASCII character replaced by a LaTeX macro (a combining
/// circumflex hats the character before it); one without a mapping shows as `[U+XXXX]`.
pub fn latex_unicode(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars().peekable();
    while let Some(ch) = chars.next() {
        let base = match unicode_macro(ch) {
            Some(m) => m.to_string(),
            None if ch.is_ascii() => ch.to_string(),
            None => format!("[U+{:04X}]", u32::from(ch)),
        };
        if chars.peek() == Some(&'\u{302}') {
            chars.next();
            let _ = write!(out, "\\ensuremath{{\\hat{{{base}}}}}");
        } else {
            out.push_str(&base);
        }
    }
    out
}

fn unicode_macro(ch: char) -> Option<&'static str> {
    if ch.is_ascii() {
        return None;
    }
    Some(match ch {
        '²' => "\\ensuremath{^2}",
        '³' => "\\ensuremath{^3}",
        '⁴' => "\\ensuremath{^4}",
        '¹' => "\\ensuremath{^1}",
        '⁰' => "\\ensuremath{^0}",
        '⁻' => "\\ensuremath{^-}",
        'ᵀ' => "\\ensuremath{^\\top}",
        '‖' => "\\ensuremath{\\|}",
        '−' => "\\ensuremath{-}",
        '—' => "---",
        '–' => "--",
        '°' => "\\ensuremath{^\\circ}",
        '×' => "\\ensuremath{\\times}",
        '·' => "\\ensuremath{\\cdot}",
        '≤' => "\\ensuremath{\\le}",
        '≥' => "\\ensuremath{\\ge}",
        '≈' => "\\ensuremath{\\approx}",
        '±' => "\\ensuremath{\\pm}",
        '→' => "\\ensuremath{\\rightarrow}",
        '√' => "\\ensuremath{\\surd}",
        '∞' => "\\ensuremath{\\infty}",
        'Σ' => "\\ensuremath{\\Sigma}",
        '…' => "\\ldots{}",
        '“' => "``",
        '”' => "''",
        '‘' => "`",
        '’' => "'",
        '†' => "\\dag{}",
        '✔' => "\\ensuremath{\\checkmark}",
        '✘' => "\\ensuremath{\\times}",
        'µ' | 'μ' => "\\ensuremath{\\mu}",
        'α' => "\\ensuremath{\\alpha}",
        'β' => "\\ensuremath{\\beta}",
        'γ' => "\\ensuremath{\\gamma}",
        'δ' => "\\ensuremath{\\delta}",
        'Δ' => "\\ensuremath{\\Delta}",
        'ε' => "\\ensuremath{\\varepsilon}",
        'θ' => "\\ensuremath{\\theta}",
        'λ' => "\\ensuremath{\\lambda}",
        'π' => "\\ensuremath{\\pi}",
        'σ' => "\\ensuremath{\\sigma}",
        'τ' => "\\ensuremath{\\tau}",
        'χ' => "\\ensuremath{\\chi}",
        'ω' => "\\ensuremath{\\omega}",
        'Ω' => "\\ensuremath{\\Omega}",
        'á' => "\\'a",
        'é' => "\\'e",
        'í' => "\\'{\\i}",
        'ó' => "\\'o",
        'ú' => "\\'u",
        'ü' => "\\\"u",
        'ö' => "\\\"o",
        'ä' => "\\\"a",
        'ñ' => "\\~n",
        '\u{a0}' => "~",
        _ => return None,
    })
}
