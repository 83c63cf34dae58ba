"""USD compliance checks of a scene, as lists of messages.

``UsdUtils.ComplianceChecker`` is gone from usd-core 26.11: its rules now live in the
``UsdValidation`` framework (``usdchecker`` runs the same validators). Every registered validator
is run on the composed stage, variants included (each variant of each set is selected in turn).
A scene that grades its elements by evidence (:mod:`scenes.evidence`) is also checked for
gprims, materials and lights without a level, which are warnings.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["check_compliance"]


def _run(stage, context):
    from pxr import UsdValidation

    from scenes.evidence import ATTRIBUTE, evidence_gaps

    errors, warnings = [], []
    if any(prim.HasAttribute(ATTRIBUTE) for prim in stage.Traverse()):
        warnings += [f"EvidenceLevel: no {ATTRIBUTE} on it or an ancestor ({path})"
                     for path in evidence_gaps(stage)]
    for issue in context.Validate(stage):
        sites = ", ".join(str(s.GetPrim().GetPath()) for s in issue.GetSites()
                          if s.GetPrim()) or "stage"
        text = f"{issue.GetName()}: {issue.GetMessage()} ({sites})"
        (errors if issue.GetType() == UsdValidation.ValidationErrorType.Error
         else warnings).append(text)
    return errors, warnings


def check_compliance(path) -> tuple[list[str], list[str]]:
    """(errors, warnings) of every UsdValidation validator on ``path`` and its variants.

    Raises
    ------
    ValueError
        ``path`` is missing or not a readable USD layer (named).
    """
    from pxr import Tf, Usd, UsdValidation

    if not Path(path).is_file():
        raise ValueError(f"{path}: no such file; give a .usd, .usda, .usdc or .usdz scene")
    try:
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as error:
        reason = " ".join(str(error).split())[:300]
        raise ValueError(f"{path}: not a readable USD layer ({reason})") from None
    registry = UsdValidation.ValidationRegistry()
    context = UsdValidation.ValidationContext(registry.GetOrLoadAllValidators())
    errors, warnings = _run(stage, context)
    for prim in stage.Traverse():
        for set_name in prim.GetVariantSets().GetNames():
            vset = prim.GetVariantSets().GetVariantSet(set_name)
            for variant in vset.GetVariantNames():
                session = Usd.Stage.Open(str(path))
                with Usd.EditContext(session, session.GetSessionLayer()):
                    session.GetPrimAtPath(prim.GetPath()).GetVariantSets().SetSelection(
                        set_name, variant)
                more_errors, more_warnings = _run(session, context)
                errors += [f"[{set_name}={variant}] {e}" for e in more_errors if e not in errors]
                warnings += [f"[{set_name}={variant}] {w}" for w in more_warnings
                             if w not in warnings]
    return errors, warnings
