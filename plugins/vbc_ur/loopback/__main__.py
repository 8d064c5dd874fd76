"""``python -m vbc_ur.loopback``: a loopback UR controller on 127.0.0.1 until Ctrl-C."""

from __future__ import annotations

import logging
import time

from .controller import LoopbackController

log = logging.getLogger("vbc_ur.loopback")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    with LoopbackController() as ctl:
        log.info(
            "loopback UR controller: RTDE %d, dashboard %d, script %s (Ctrl-C stops)",
            ctl.ports.rtde,
            ctl.ports.dashboard,
            ctl.ports.script,
        )
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            log.info(
                "stopping; %d commands, %d servoL packages seen",
                len(ctl.commands),
                len(ctl.servo_targets),
            )


if __name__ == "__main__":
    main()
