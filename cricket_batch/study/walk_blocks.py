"""Walking in blocks: the trial's loop on a block of engine steps planned ahead.

Where the controller knows its next commands (``Controller.command_plan``: a keyframe
move's quintic targets, a hold, a roll) and the engine can take them in one call
(``Engine.run_plan``, MuJoCo: ``engine.mujoco_replay``), the engine steps the whole span
first; then the loop runs as it does step by step - the controller's update, the servo's
and the drive's reports, the meter, the sampler and the judge - with the engine's read
side answering from the block's record.  After each update the controller's commands are
compared with the planned ones: where they differ (a standing pod reached down, a move or
a roll ended, the script went on), the engine steps the block again up to that step and
the loop goes on from there one step at a time.  Every number the loop sees is the one it
sees step by step, so the trial is exactly the step-by-step one (tested).
"""

from __future__ import annotations

# a block of fewer steps saves less than it costs
MIN_STEPS = 4
# after the engine refused a block (a per-step rule acts in it): samples step by step
REFUSED_SAMPLES = 10
# the first block's samples, and again after a block the controller left early: a roll
# ends where its condition holds, and the steps a block takes past that are stepped for
# nothing (and the block again up to there); each block run to its end doubles the next,
# up to MAX_SAMPLES (and ``mujoco.block_samples``)
FIRST_SAMPLES = 5
MAX_SAMPLES = 40


class WalkBlocks:
    """The walking blocks of one trial's loop (``trial._Loop``)."""

    def __init__(self, loop, cfg):
        self.loop = loop
        samples = min(cfg.mujoco.block_samples, MAX_SAMPLES)
        self.cap = max(MIN_STEPS, samples * loop.sample_every)
        self.first = min(self.cap, FIRST_SAMPLES * loop.sample_every)
        self.size = self.first  # the next block's steps at most
        self.cool = 0  # no block before this step

    @staticmethod
    def fits(cfg, ctx, observer) -> bool:
        """Blocks for this trial: no observer (it reads the engine at every sample), an
        engine that takes planned blocks, blocks not switched off."""
        sim = ctx.sim
        return observer is None and cfg.mujoco.block_samples > 0 and sim.supports_blocks

    def run(self, n0: int, torques: list, speeds: list):
        """Step ``n0`` (its update, servo and drive done: ``torques``, ``speeds``) and the
        planned steps after it in one block.  None: no block (step ``n0`` as usual); else
        ``(n, verdict, resume)``: the verdict after step ``n``, or the step ``n`` to go on
        from (``resume``: its update done)."""
        loop = self.loop
        ctx, ctrl, sim = loop.ctx, loop.ctrl, loop.sim
        plan = ctrl.command_plan(ctx, self.size - 1)
        if plan is None or len(plan[0]) < MIN_STEPS - 1:
            return None
        rp = sim.run_plan(*plan)
        if rp is None:
            self.cool = n0 + REFUSED_SAMPLES * loop.sample_every
            return None
        return self._replay(rp, n0, torques, speeds)

    def _replay(self, rp, n0: int, torques: list, speeds: list):
        loop = self.loop
        ctx, update = loop.ctx, loop.ctrl.update
        record, sample = loop.meter.record, loop.sample
        dt, every = loop.dt, loop.sample_every
        belts = list(ctx.belt_speed_m_s)
        rp.start()
        record(torques, speeds)
        n = n0 + 1
        if n % every == 0:
            rp.at(0)
            verdict = sample(n, torques)
            if verdict is not None:
                rp.end(0)
                return n, verdict, False
        for i in range(1, rp.n):
            rp.at(i - 1)  # the reads before step i: after step i - 1
            ctx.t_s = n * dt
            ctx.sample_due = (n + 1) % every == 0
            update(ctx)
            if not rp.matches(i) or ctx.belt_speed_m_s != belts:
                rp.redo(i)
                self.size = self.first
                return n, None, True
            tau, om = rp.report(i - 1)  # what servo() and drive() would return
            record(tau, om)
            n += 1
            if n % every == 0:
                rp.at(i)
                verdict = sample(n, tau)
                if verdict is not None:
                    rp.end(i)
                    return n, verdict, False
        rp.finish()
        self.size = min(self.cap, 2 * self.size)
        return n, None, False
