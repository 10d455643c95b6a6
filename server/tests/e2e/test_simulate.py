"""`modelica/simulate` end to end: the payload of the results webview
(causa-result/1), `$/progress` on the client's token, a parameter re-run
that compiles nothing, errors as a report, and cancellation."""

import asyncio
import os
import pathlib
import time

import pytest
from lsprotocol import types
from pytest_lsp import LanguageClient

from conftest import REPO, open_file, wait_until

BALL = REPO / "test-fixtures" / "sim" / "bouncing-ball.mo"
BROKEN = REPO / "test-fixtures" / "report" / "broken.mo"


async def simulate(client: LanguageClient, **params):
    return await client.protocol.send_request_async("modelica/simulate", params)


def value(obj, key):
    return obj[key] if isinstance(obj, dict) else getattr(obj, key)


@pytest.mark.asyncio
async def test_simulate_returns_the_payload_with_progress(client: LanguageClient):
    uri = open_file(client, BALL)
    t = time.monotonic()
    answer = await simulate(
        client, textDocument={"uri": uri}, stop=2.5, workDoneToken="sim-1"
    )
    first = time.monotonic() - t
    assert value(answer, "ok") is True
    assert value(answer, "rerun") is False
    payload = value(answer, "payload")
    assert value(payload, "schema") == "causa-result/1"
    assert value(payload, "model") == "BouncingBall"
    names = [value(v, "name") for v in value(payload, "variables")]
    assert names[:2] == ["h", "v"]
    assert len(value(value(payload, "signals"), "h")) == len(value(payload, "time"))
    phases = [value(p, "phase") for p in value(value(answer, "report"), "phases")]
    assert phases == ["parse", "flatten", "dae", "solve", "init", "simulate"]
    # $/progress on the token: begin … end (the end may trail the response).
    def kinds():
        return [
            getattr(p, "kind", None) or (p.get("kind") if isinstance(p, dict) else None)
            for p in client.progress_reports.get("sim-1", [])
        ]

    await wait_until(lambda: kinds()[-1:] == ["end"], what="the progress end")
    assert kinds()[0] == "begin", kinds()

    # A parameter change re-runs the lowered model without compiling.
    t = time.monotonic()
    again = await simulate(
        client, textDocument={"uri": uri}, parameters={"e": 0.5}
    )
    rerun = time.monotonic() - t
    assert value(again, "ok") is True and value(again, "rerun") is True
    params = {value(p, "name"): value(p, "value") for p in value(value(again, "payload"), "parameters")}
    assert params["e"] == 0.5
    # The first run had its own stop time: a plain Simulate compiles for
    # the experiment's settings instead of re-running that one.
    plain = await simulate(client, textDocument={"uri": uri})
    assert value(plain, "ok") is True and value(plain, "rerun") is False
    phases = [value(p, "phase") for p in value(value(again, "report"), "phases")]
    assert phases == ["simulate"]
    # The ball bounces lower: the peak after the first bounce drops.
    h0 = value(value(value(answer, "payload"), "signals"), "h")
    h1 = value(value(value(again, "payload"), "signals"), "h")
    assert max(h1[len(h1) // 2 :]) < max(h0[len(h0) // 2 :])
    print(f"simulate {first * 1000:.0f} ms, parameter re-run {rerun * 1000:.0f} ms")


@pytest.mark.asyncio
async def test_a_failing_model_answers_with_the_error(client: LanguageClient):
    uri = open_file(client, BROKEN)
    answer = await simulate(client, textDocument={"uri": uri})
    assert value(answer, "ok") is False
    assert value(answer, "payload") is None
    error = value(value(answer, "report"), "error")
    assert value(error, "phase") == "flatten"


@pytest.mark.asyncio
async def test_a_cancelled_simulation_does_not_block_the_next(client: LanguageClient):
    uri = open_file(client, BALL)
    long = asyncio.ensure_future(
        simulate(client, textDocument={"uri": uri}, stop=400.0, interval=1e-4)
    )
    await asyncio.sleep(0.3)
    long.cancel()  # pygls sends $/cancelRequest
    with pytest.raises(asyncio.CancelledError):
        await long
    t = time.monotonic()
    answer = await simulate(client, textDocument={"uri": uri})
    assert value(answer, "ok") is True
    assert time.monotonic() - t < 10, "the next simulation waits for the cancelled one"


@pytest.mark.asyncio
async def test_msl_example_simulate_and_rerun_timings(client: LanguageClient):
    """The benchmark of the issue: an MSL example of under 100 equations,
    from the request to the payload, then a parameter re-run."""
    msl = os.environ.get("CAUSA_MSL")
    if not msl:
        pytest.skip("CAUSA_MSL is not set")
    path = pathlib.Path(msl) / "Modelica/Mechanics/Translational/Examples/Damper.mo"
    uri = open_file(client, path)
    model = "Modelica.Mechanics.Translational.Examples.Damper"
    t = time.monotonic()
    answer = await simulate(client, textDocument={"uri": uri}, model=model)
    cold = time.monotonic() - t
    assert value(answer, "ok") is True, value(answer, "report")
    sizes = value(value(answer, "report"), "sizes")
    assert value(sizes, "scalar_equations") < 100
    t = time.monotonic()
    warm = await simulate(client, textDocument={"uri": uri}, model=model)
    warm_s = time.monotonic() - t
    t = time.monotonic()
    again = await simulate(client, textDocument={"uri": uri}, model=model, parameters={"damper1.d": 10.0})
    rerun = time.monotonic() - t
    assert value(again, "rerun") is True
    assert value(warm, "ok") is True
    # Nothing changed: the second run reuses the compiled model.
    assert value(warm, "rerun") is True
    assert [value(p, "phase") for p in value(value(warm, "report"), "phases")] == ["simulate"]

    def parameter(answer, name):
        return next(value(p, "value") for p in value(value(answer, "payload"), "parameters")
                    if value(p, "name") == name)

    # A plain Simulate after the parameter change runs the compiled values.
    compiled_d = parameter(answer, "damper1.d")
    assert parameter(again, "damper1.d") == 10.0 != compiled_d
    plain = await simulate(client, textDocument={"uri": uri}, model=model)
    assert value(plain, "rerun") is True and parameter(plain, "damper1.d") == compiled_d
    assert value(value(plain, "payload"), "signals") == value(value(answer, "payload"), "signals")
    print(
        f"Damper ({value(sizes, 'scalar_equations')} equations): first simulate {cold * 1000:.0f} ms, "
        f"again {warm_s * 1000:.0f} ms, parameter re-run {rerun * 1000:.0f} ms "
        f"(in the server: {value(answer, 'seconds') * 1000:.0f}, {value(warm, 'seconds') * 1000:.0f}, "
        f"{value(again, 'seconds') * 1000:.0f} ms)"
    )
