"""``study help [TOPIC]``: the documentation shipped with the package, one page at a time.

``study help`` lists the topics (each page's title); ``study help measurements`` prints
``docs/measurements.md``, ``study help cli/calibrate`` the ``calibrate`` command's page.
The pages are the repository's ``docs/`` folder, which a wheel carries inside the
package (:func:`study.resources.docs_dir`), so a help text may point to them from
anywhere.
"""

from __future__ import annotations

import argparse
import difflib


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study help`` and its topic."""
    p = subparsers.add_parser(
        "help", help="print a page of the documentation (list them: study help)"
    )
    p.add_argument(
        "topic", nargs="?", help="a page, e.g. measurements or cli/calibrate (default: list them)"
    )
    p.set_defaults(func=run)
    return p


def _title(text: str) -> str:
    """The page's first heading, without its ``#``."""
    return next(
        (line.lstrip("#").strip() for line in text.splitlines() if line.startswith("#")), ""
    )


def run(args: argparse.Namespace) -> int:
    """Print the topic's page, or the list of topics."""
    from study.errors import ConfigError
    from study.resources import doc_topics

    topics = doc_topics()
    if args.topic is None:
        width = max(map(len, topics))
        print("study help TOPIC prints one of these pages:")
        for name, page in topics.items():
            print(f"  {name:<{width}}  {_title(page.read_text(encoding='utf-8'))}")
        return 0
    topic = args.topic.removesuffix(".md").removeprefix("docs/")
    if topic not in topics:
        close = difflib.get_close_matches(topic, list(topics), 1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ConfigError(
            f"help topic {args.topic!r}: not found; {hint}list the topics with 'study help'"
        )
    print(topics[topic].read_text(encoding="utf-8"), end="")
    return 0
