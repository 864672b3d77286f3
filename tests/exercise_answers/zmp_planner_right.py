"""A reference answer to zmp-planner: the CoM of the linear inverted pendulum whose ZMP
follows a reference on the feet (preview control), planned from DART's CoM at every phase
start: walking.com_planners.ZMPPreviewPlanner's gains, its phase plans passed on, with
feedback from the measured state instead of the plan's own."""
import dataclasses

from walking.com_planners import CoMPlanner, ZMPPreviewPlanner


class PreviewWithFeedback(CoMPlanner):
    name = "preview with feedback"

    def __init__(self):
        self.preview = ZMPPreviewPlanner()

    def phase_plan(self, ctx):
        ctx = dataclasses.replace(ctx, params=ctx.params.replace(preview_feedback=True))
        return self.preview.phase_plan(ctx)

    def ghost(self):
        return self.preview.ghost()


def make_planner():
    return PreviewWithFeedback()
