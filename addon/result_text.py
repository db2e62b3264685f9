# SPDX-License-Identifier: GPL-3.0-or-later
"""A solve result in words: the panel's result box, the report image's caption, the status-bar line.

One wording for every place that shows a result: each quantity is written by one function here, and
the three places put the same pieces together. The input is the core's result dict (`solve_json`,
"px" units, with the add-on's `solve_seconds`). Pure Python without bpy, so it is tested without
Blender: `translate` is Blender's pgettext_iface for labels and pgettext_rpt for reports (the
identity by default), applied to every template before it is filled, as Blender's own add-ons do;
the templates are written as calls of `_`, the name Blender's message extraction looks for.
"""


def _same(text):
    return text


def pairs_used(result):
    """How many pairs the solve used (enabled, not check points)."""
    return sum(1 for r in result["residuals"] if r.get("enabled", True) and r.get("flag") != "check")


def _error(err, digits, _):
    return _(" +- {err:.{digits}f}").format(err=err, digits=digits) if err is not None else ""


def fit(result, translate=_same):
    """'RMS 0.396 px, sigma0 0.298 px': how well the pairs used fit."""
    _ = translate
    sigma0 = result.get("sigma0")
    if sigma0 is None:
        return _("RMS {rms:.3f} px, sigma0 - (no redundancy)").format(rms=result["rms"])
    return _("RMS {rms:.3f} px, sigma0 {sigma0:.3f} px").format(rms=result["rms"], sigma0=sigma0)


def check(result, translate=_same):
    """'check points RMS 0.512 px' when there are check points, else ''."""
    _ = translate
    if result.get("check_rms") is None:
        return ""
    return _("check points RMS {rms:.3f} px").format(rms=result["check_rms"])


def headline(result, translate=_same):
    """'RMS 0.40 px, 26 pairs, 12 ms': how the last solve went, at a glance."""
    _ = translate
    return _("RMS {rms:.2f} px, {used}, {ms:.0f} ms").format(
        rms=result["rms"], used=used(result, translate), ms=1000.0 * result.get("solve_seconds", 0.0)
    )


def used(result, translate=_same):
    """'26 pairs', or '2 pairs, 8 lines' when lines were solved too."""
    _ = translate
    lines = lines_used(result)
    if lines:
        return _("{n} pairs, {k} lines").format(n=pairs_used(result), k=lines)
    return _("{n} pairs").format(n=pairs_used(result))


def lines_used(result):
    """How many lines the solve used (those with residuals)."""
    return sum(1 for r in result.get("lines", []) if r.get("residuals") is not None)


def position(result, translate=_same, errors=True):
    """['X0 9.8032 +- 0.0048', 'Y0 ...', 'Z0 ...'] in the world's units (errors=False: no +-)."""
    _ = translate
    std = (result.get("std_errors") or {}).get("position") if errors else None
    std = std or [None] * 3
    return [
        _("{axis}0 {value:.4f}").format(axis=axis, value=value) + _error(err, 4, _)
        for axis, value, err in zip("XYZ", result["position"], std)
    ]


def attitude(result, translate=_same, errors=True):
    """['omega 87.3472 deg +- 0.0269', 'phi ...', 'kappa ...'] (errors=False: no +-)."""
    _ = translate
    std = (result.get("std_errors") or {}).get("omega_phi_kappa") if errors else None
    std = std or [None] * 3
    return [
        _("{name} {value:.4f} deg").format(name=name, value=value) + _error(err, 4, _)
        for name, value, err in zip(("omega", "phi", "kappa"), result["omega_phi_kappa"], std)
    ]


def interior(result, translate=_same):
    """The focal length in pixels (with its standard error when solved), the principal point when
    solved, and the radial distortion when there is any."""
    _ = translate
    solved = result.get("solved", [])
    std = result.get("std_errors") or {}
    err = std.get("focal_length") if "focal_length" in solved else None
    lines = [_("focal length {f:.2f} px").format(f=result["focal_length"]) + _error(err, 2, _)]
    if "principal_point" in solved:
        # One coordinate a line, each with its standard error: the sidebar is narrow.
        pp_err = std.get("principal_point") or [None, None]
        for name, value, e in zip(("u0", "v0"), result["principal_point"], pp_err):
            lines.append(_("{name} {value:.1f} px").format(name=name, value=value) + _error(e, 1, _))
    dist = result.get("distortion") or {}
    if any(dist.values()):
        lines.append(_("k1 {k1:.5f}  k2 {k2:.5f}  k3 {k3:.5f}").format(**dist))
    return lines


def flagged(result, translate=_same):
    """'flagged: A, B' for the pairs found wrong or swapped, else ''."""
    _ = translate
    return _("flagged: {names}").format(names=", ".join(result["outliers"])) if result.get("outliers") else ""


def constraints(result):
    """The core's words on which constraints fixed what ("focal length: from the vanishing points of
    x and y"), one a line; the core's own text, as its warnings are."""
    words = result.get("constraints") or []
    return [words] if isinstance(words, str) else [str(w) for w in words]


def line_residuals(result, translate=_same):
    """[(line, is_alert)]: each line's RMS residual in px, the worst (or a flagged one) marked."""
    _ = translate
    lines = [r for r in result.get("lines", []) if r.get("rms") is not None]
    if not lines:
        return []
    worst = max(lines, key=lambda r: r["rms"])["name"] if len(lines) > 1 else None
    out = []
    for r in lines:
        text = _("line {name}: {rms:.2f} px").format(name=r["name"], rms=r["rms"])
        alert = bool(r.get("flag")) or r["name"] == worst
        if r.get("flag"):
            text += _(" ({flag})").format(flag=r["flag"])
        elif r["name"] == worst:
            text += _(" (worst)")
        out.append((text, alert))
    return out


def run(result, translate=_same):
    """'4 iterations, seed: three-point'."""
    _ = translate
    return _("{n} iterations, seed: {method}").format(n=result["iterations"], method=result["seed"]["method"])


def details(result, translate=_same):
    """The panel's result box: [(line, is_alert)], one quantity a line (the sidebar is narrow)."""
    lines = [(fit(result, translate), False)]
    if check(result, translate):
        lines.append((check(result, translate), False))
    lines += [(line, False) for line in position(result, translate) + attitude(result, translate)]
    lines += [(line, False) for line in interior(result, translate)]
    if "principal_point" not in result.get("solved", []):
        u0, v0 = result["principal_point"]
        text = translate("u0, v0 {u0:.1f}, {v0:.1f} px (fixed)").format(u0=u0, v0=v0)
        lines.append((text, False))
    if flagged(result, translate):
        lines.append((flagged(result, translate), True))
    lines += [(line, False) for line in constraints(result)]
    lines += line_residuals(result, translate)
    lines.append((run(result, translate), False))
    return lines


def caption(result, name, residual_scale, translate=_same):
    """The report image's caption: four lines, the same pieces as the panel, several to a line."""
    _ = translate
    last = "; ".join(
        interior(result, translate)
        + [_("residual vectors x{scale:g}").format(scale=residual_scale)]
        + ([flagged(result, translate)] if result.get("outliers") else [])
    )
    first = _("{name}: {n} pairs, {fit}").format(name=name, n=pairs_used(result), fit=fit(result, translate))
    return [
        ", ".join([first] + ([check(result, translate)] if check(result, translate) else [])),
        ", ".join(position(result, translate)),
        ", ".join(attitude(result, translate)),
        last,
    ]


def status(result, translate=_same):
    """One line for the status bar and the Info log (the standard errors are in the panel)."""
    _ = translate
    return _("Solved: {fit}, {used}; {position}; {attitude}; {run}").format(
        fit=", ".join(
            [fit(result, translate)] + ([check(result, translate)] if check(result, translate) else [])
        ),
        used=used(result, translate),
        position=", ".join(position(result, translate, errors=False)),
        attitude=", ".join(attitude(result, translate, errors=False)),
        run=run(result, translate),
    )


def solved(result, translate=_same):
    """'Solved: RMS 0.40 px, 26 pairs, 12 ms': the report after a click or drag (live solving)."""
    _ = translate
    return _("Solved: {headline}").format(headline=headline(result, translate))
