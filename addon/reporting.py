# SPDX-License-Identifier: GPL-3.0-or-later
"""How an operator refuses: one report naming the problem, then CANCELLED, for every operator.

An operator class takes the `Reporting` mixin and writes `run(context)` instead of `execute`. What
the user can fix (the core's `ResectionError`, and the other exception types an operator lists in
`handled`) becomes one report, at `failure_level` ('ERROR' by default), with the text of
`failure`, a template filled with the error ({error}) and the active photo match ({camera}); then
the operator returns {'CANCELLED'}, so Blender pushes no undo step and nothing was changed (every
check comes before the first change). `run` returns the operator's result set, or None for
{'FINISHED'}. Anything else (a bug) is not caught: Blender shows its traceback.
"""

from bpy.app.translations import pgettext_n as n_
from bpy.app.translations import pgettext_rpt as rpt_

from ..core import ResectionError
from ..core.formats.survey_files import NOTHING_IMPORTED
from . import state


def shown_names(names, n=3):
    """The first n names for a message, then " ..." when there are more."""
    return ", ".join(names[:n]) + (" ..." if len(names) > n else "")


class Reporting:
    """Mixin for operators: `execute` runs `run`; a handled exception is reported once and cancels."""

    failure = "{error}"  # subclasses mark theirs with n_ (for translation); rpt_ translates it when used
    failure_level = "ERROR"
    handled = (ResectionError,)

    def execute(self, context):
        return self.attempt(self.run, context)

    def attempt(self, action, context, *args):
        """action(context, *args) with the refusal of this operator: its result, or {'CANCELLED'}."""
        try:
            done = action(context, *args)
        except self.handled as exc:
            self.refuse(context, exc)
            return {"CANCELLED"}
        return {"FINISHED"} if done is None else done

    def reason(self, exc):
        """The error's text as the report shows it."""
        return str(exc)

    def refuse(self, context, exc):
        cam = state.active_photo_match(context)
        text = rpt_(self.failure).format(error=self.reason(exc), camera=cam.name if cam is not None else "")
        self.report({self.failure_level}, text)


class ImportReporting(Reporting):
    """For imports: all or nothing, so a refusal starts with "Nothing imported:" (said once)."""

    failure = n_("Nothing imported: {error}")

    def reason(self, exc):
        # The core's note on a refused file: these operators say it in their own first words.
        return str(exc).replace(NOTHING_IMPORTED, "")
