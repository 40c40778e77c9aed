"""The README's Python examples run and print what the README says they print.

Every fenced ``python`` block of README.md is a complete script. When the next
fenced block is a ``text`` block, the script's standard output must be exactly
that text (trailing spaces aside). The examples need no ROS.
"""

import contextlib
import io
import pathlib
import re
from typing import List, NamedTuple, Optional

import pytest

README = pathlib.Path(__file__).resolve().parents[1] / 'README.md'
_FENCE = re.compile(r'^```(\w*)\n(.*?)^```$', re.MULTILINE | re.DOTALL)


class Example(NamedTuple):
    line: int
    code: str
    expected: Optional[str]


def readme_examples(text: str) -> List[Example]:
    """The ``python`` blocks of a Markdown text, each with the ``text`` block after it."""
    blocks = [(match.group(1), match.group(2), text.count('\n', 0, match.start()) + 1)
              for match in _FENCE.finditer(text)]
    examples = []
    for index, (language, body, line) in enumerate(blocks):
        if language != 'python':
            continue
        following = blocks[index + 1] if index + 1 < len(blocks) else None
        expected = following[1] if following is not None and following[0] == 'text' else None
        examples.append(Example(line, body, expected))
    return examples


def run_example(code: str, name: str) -> str:
    """Run ``code`` as a fresh ``__main__`` script and return what it printed."""
    output = io.StringIO()
    with contextlib.redirect_stdout(output):
        exec(compile(code, name, 'exec'), {'__name__': '__main__'})
    return output.getvalue()


def _lines(text: str) -> List[str]:
    return [line.rstrip() for line in text.strip('\n').splitlines()]


EXAMPLES = readme_examples(README.read_text(encoding='utf-8'))


def test_the_readme_has_examples_with_their_output():
    assert len(EXAMPLES) >= 3
    assert all(example.expected for example in EXAMPLES)


@pytest.mark.parametrize('example', EXAMPLES, ids=[f'line{e.line}' for e in EXAMPLES])
def test_readme_example_prints_what_the_readme_says(example):
    printed = run_example(example.code, f'README.md:{example.line}')
    if example.expected is not None:
        assert _lines(printed) == _lines(example.expected)


def test_the_parser_pairs_each_block_with_the_output_after_it():
    text = ('intro\n```python\nprint(1)\n```\n\n```text\n1\n```\n'
            '```bash\nls\n```\n```python\nprint(2)\n```\n```python\nx = 3\n```\n')
    examples = readme_examples(text)
    assert [example.expected for example in examples] == ['1\n', None, None]
    assert [example.line for example in examples] == [2, 12, 15]


def test_a_wrong_expected_output_is_caught():
    example = readme_examples('```python\nprint(0.5)\n```\n```text\n0.25\n```\n')[0]
    assert _lines(run_example(example.code, 'x')) != _lines(example.expected)
