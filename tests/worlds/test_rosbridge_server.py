"""The test rosbridge server itself: it leaves nothing behind when it closes."""

from __future__ import annotations

import gc
import logging

from tests.worlds.rosbridge_server import RosbridgeServer


def test_closing_the_server_leaves_no_pending_task(caplog):
    """Its queue deliverer runs forever; left pending, asyncio printed "Task was destroyed but
    it is pending! ... RosbridgeServer._deliver()" at the end of every test run."""
    caplog.set_level(logging.ERROR, logger="asyncio")
    server = RosbridgeServer()
    assert server.port > 0
    server.close()
    del server
    gc.collect()
    assert not [r for r in caplog.records if "destroyed but it is pending" in r.getMessage()]
