"""``vaa report``: one self-contained HTML page about a flight (figures embedded, no network).

The page holds: the flight's summary (start, duration, messages, the FSM
states flown with their times), the error table of ``vaa evaluate`` when the
bag (or ``--truth``) has ``/sim/truth`` and an estimate (or, without truth,
against ``/reference/odom``, the autopilot's estimate: a reference, not
truth, over the whole record after 10 s and its airborne part), the largest true
tilt, the message rates and losses per topic (as ``ros2 bag info`` lists the
topics, plus the largest gap and the messages a periodic topic lost), every
figure of ``vaa plot`` as an inline PNG, and the command line that made it.

Times are header stamps where a message starts with one (simulated time in a
lockstep run, whose receive times pause with the simulator), else receive
times. Losses: in a periodic stream (at least 10 messages, 90 % of the gaps
within 25 % of the median), a gap longer than 1.5 median periods counts
``round(gap / median) - 1`` messages lost; a topic published on change has
none ("-").
"""

from __future__ import annotations

import base64
import dataclasses
import datetime
import html
import io
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np

from vaa_bag import iter_messages
from vaa_common.ros_cdr import message_class
from vaa_tools import plot
from vaa_tools.evaluate import quat_to_matrix


@dataclasses.dataclass(frozen=True)
class TopicStats:
    """One row of the message table."""

    topic: str
    type: str
    count: int
    rate_hz: float
    max_gap_ms: float
    lost: int | None                 # None: not a periodic topic
    clock: str                       # 'stamp' (header stamps) or 'log' (receive times)


def _stamped(type_name: str) -> bool:
    """Whether the type's CDR starts with a stamp (a std_msgs/Header or a Time first)."""
    try:
        cls = message_class(type_name)
    except (ImportError, AttributeError):
        return False
    first = next(iter(cls.get_fields_and_field_types().values()), '')
    return first in ('std_msgs/Header', 'builtin_interfaces/Time')


def _periodic_losses(gaps: np.ndarray) -> int | None:
    """Messages missing from a periodic stream, or None if the stream is not periodic."""
    if gaps.size < 9:
        return None
    median = float(np.median(gaps))
    if median <= 0.0 or np.mean(np.abs(gaps - median) <= 0.25 * median) < 0.9:
        return None
    long = gaps[gaps > 1.5 * median]
    return int(np.sum(np.maximum(np.round(long / median) - 1, 0)))


def topic_stats(bag: Path) -> list[TopicStats]:
    """Count, mean rate, largest gap and the losses of every topic.

    Times are the header stamps where the message starts with one (simulated
    time in a lockstep run, where the receive times pause with the simulator),
    else the receive (log) times.
    """
    times: dict[str, list[int]] = {}
    types: dict[str, str] = {}
    stamped: dict[str, bool] = {}
    for m in iter_messages(bag, in_order=False):
        if m.topic not in types:
            types[m.topic] = m.type
            stamped[m.topic] = _stamped(m.type) and len(m.data) >= 12
        if stamped[m.topic] and len(m.data) >= 12:
            sec, nsec = struct.unpack_from('<iI' if m.data[1] == 1 else '>iI', m.data, 4)
            times.setdefault(m.topic, []).append(sec * 1_000_000_000 + nsec)
        else:
            times.setdefault(m.topic, []).append(m.log_time_ns)
    rows = []
    for topic in sorted(times):
        t = np.sort(np.array(times[topic], dtype=np.int64)) * 1e-9
        n = len(t)
        span = float(t[-1] - t[0]) if n > 1 else 0.0
        gaps = np.diff(t)
        rows.append(TopicStats(topic, types[topic], n, (n - 1) / span if span > 0 else math.nan,
                               float(gaps.max()) * 1e3 if gaps.size else math.nan,
                               _periodic_losses(gaps), 'stamp' if stamped[topic] else 'log'))
    return rows


def _png(fig: Any, dpi: int) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=dpi)
    return base64.b64encode(buf.getvalue()).decode('ascii')


def _table(header: list[str], rows: list[list[str]], numeric_from: int = 1) -> str:
    head = ''.join(f'<th>{html.escape(h)}</th>' for h in header)
    body = ''.join(
        '<tr>' + ''.join(f'<td class="{"num" if k >= numeric_from else ""}">{html.escape(c)}'
                         '</td>' for k, c in enumerate(row)) + '</tr>' for row in rows)
    return f'<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _fmt(value: float, spec: str = '{:.3f}') -> str:
    return spec.format(value) if isinstance(value, int | float) and math.isfinite(value) else '-'


_CSS = '''
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1.2em 0; } img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #555; } code { background: #f4f4f4; padding: 1px 4px; }
.note { color: #555; font-size: 0.9em; }
'''


def _reference_table(bag: Path, ref_bag: Path) -> str:
    """The ``vaa evaluate --reference`` table (whole record after 10 s, airborne) as HTML."""
    from vaa_tools import compare, evaluate
    from vaa_tools.evaluate_cmd import REFERENCE_LABEL, REFERENCE_ROWS, reference_scores

    try:
        scores = reference_scores(evaluate.load_estimates(bag, plot.EST),
                                  evaluate.load_reference(ref_bag, plot.REFERENCE), 10.0, None)
    except evaluate.EvaluationError as exc:
        scores = str(exc)
    if isinstance(scores, str):
        return f'<p class="note">vaa evaluate --reference: {html.escape(scores)}</p>'
    rows = [[key.replace('_', ' '), _fmt(scores['all'][key], spec),
             _fmt(scores['airborne'][key], spec), unit]
            for key, (unit, spec) in REFERENCE_ROWS.items()]
    return (f'<h2>Estimate {html.escape(REFERENCE_LABEL)} (<code>vaa evaluate --reference'
            '</code>, after 10 s)</h2><p class="note">' + html.escape(compare.AIRBORNE_RULE)
            + '.</p>' + _table(['metric', 'all', 'airborne', 'unit'], rows, numeric_from=1))


def build_report(bag: str | Path, truth_bag: str | Path | None = None, command: str = '',
                 dpi: int = 90) -> tuple[str, dict[str, str]]:
    """The HTML of the report and the figures skipped (name -> reason)."""
    from vaa_tools.evaluate_cmd import ROWS, evaluate_bags

    bag = Path(bag)
    flight = plot.load_flight(bag, truth_bag)
    figures, skipped = plot.draw_all(flight)
    stats = topic_stats(bag)
    end = max(float(np.max(cols['t'])) for cols in flight.topics.values())
    start_utc = datetime.datetime.fromtimestamp(flight.t0, datetime.UTC)
    parts = [f'<h1>Flight report: {html.escape(bag.name)}</h1>',
             f'<p>Bag <code>{html.escape(str(bag.resolve()))}</code>, started '
             f'{start_utc:%Y-%m-%d %H:%M:%S} UTC, {end:.1f} s, '
             f'{sum(s.count for s in stats)} messages on {len(stats)} topics.</p>']
    bands = plot.fsm_bands(flight)
    if bands:
        parts.append('<h2>States flown</h2>' + _table(
            ['state', 'from [s]', 'to [s]', 'duration [s]'],
            [[name, f'{a:.2f}', f'{b:.2f}', f'{b - a:.2f}'] for a, b, name in bands]))
    truth_source = Path(truth_bag) if truth_bag is not None else bag
    if flight.has(plot.TRUTH) and flight.has(plot.EST):
        values = evaluate_bags(bag, truth_source, 10.0, None, plot.EST, None)
        if isinstance(values, dict):
            rows = [[key.replace('_', ' '), _fmt(values[key], spec), unit]
                    for key, (unit, spec) in ROWS.items() if key in values]
            parts.append('<h2>Estimate against truth (<code>vaa evaluate</code>, after 10 s)'
                         '</h2>' + _table(['metric', 'value', 'unit'], rows))
        else:
            parts.append(f'<p class="note">vaa evaluate: {html.escape(values)}</p>')
    elif flight.has(plot.REFERENCE) and flight.has(plot.EST):
        ref_source = bag if flight.counts.get(plot.REFERENCE) else truth_source
        parts.append(_reference_table(bag, ref_source))
    if flight.has(plot.TRUTH):
        truth = flight.topics[plot.TRUTH]
        down = quat_to_matrix(truth['q'])[:, 2, 2]
        worst = math.degrees(math.acos(max(-1.0, min(1.0, float(np.min(down))))))
        parts.append(f'<p>Largest true tilt: <b>{worst:.1f} deg</b> (simulator truth).</p>')
    parts.append('<h2>Messages</h2><p class="note">Times: header stamps (simulated time '
                 'in a lockstep run) where a message has one, else receive times. Lost: gaps '
                 'of more than 1.5 periods in a periodic stream, counted in periods; - for a '
                 'topic published on change.</p>' + _table(
        ['topic', 'type', 'count', 'rate [Hz]', 'largest gap [ms]', 'lost', 'times'],
        [[s.topic, s.type, str(s.count), _fmt(s.rate_hz, '{:.1f}'), _fmt(s.max_gap_ms, '{:.1f}'),
          '-' if s.lost is None else str(s.lost), s.clock] for s in stats], numeric_from=2))
    parts.append('<h2>Figures</h2>')
    for name, fig in figures.items():
        title = fig._suptitle.get_text() if fig._suptitle is not None else name
        parts.append(f'<figure id="{name}"><img alt="{html.escape(title)}" '
                     f'src="data:image/png;base64,{_png(fig, dpi)}">'
                     f'<figcaption>{html.escape(name)}: {html.escape(title)}</figcaption>'
                     '</figure>')
    if skipped:
        parts.append('<p class="note">Not drawn: ' + '; '.join(
            f'{html.escape(k)} ({html.escape(v)})' for k, v in skipped.items()) + '</p>')
    made = datetime.datetime.now(datetime.UTC)
    parts.append(f'<p class="note">Made {made:%Y-%m-%d %H:%M:%S} UTC by '
                 f'<code>{html.escape(command or "vaa report")}</code>.</p>')
    page = ('<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<title>Flight report: {html.escape(bag.name)}</title><style>{_CSS}</style>'
            '</head><body>' + '\n'.join(parts) + '</body></html>\n')
    return page, skipped

