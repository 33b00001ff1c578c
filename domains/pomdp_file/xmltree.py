"""A small XML tree with line numbers, read safely (no DTD, no entities), for ``.pomdpx`` files.

:func:`parse_xml` reads a document with the standard library's expat parser
into :class:`Element` nodes that keep the line each element starts on, so that
every error of the ``.pomdpx`` reader can name ``FILE:LINE`` and the element.
A document type declaration is refused outright: entities can only be
declared in one, so no entity expansion (the "billion laughs") and no
external entity (a file or a URL) is ever read.  A truncated document names
the element left open.  The number of elements is bounded by
:data:`MAX_ELEMENTS` (counted as they open, before the tree grows further).

>>> root = parse_xml(b"<a x='1'>\\n <b>text</b>\\n</a>")
>>> root.tag, root.attrib, [(c.tag, c.text, c.line) for c in root.children]
('a', {'x': '1'}, [('b', 'text', 2)])
"""

from __future__ import annotations

import xml.parsers.expat as expat
from dataclasses import dataclass, field

from beliefplan.errors import ParseError

__all__ = ["Element", "parse_xml", "MAX_ELEMENTS"]

#: The most elements a document may have (each costs about half a KiB to hold).
MAX_ELEMENTS = 1_000_000


@dataclass(eq=False)
class Element:
    """One XML element: its tag, attributes, the line it opens on, its children and its own text."""

    tag: str
    attrib: dict[str, str]
    line: int
    children: list[Element] = field(default_factory=list)
    parts: list[str] = field(default_factory=list, repr=False)

    @property
    def text(self) -> str:
        """The character data directly inside the element (not its children's), stripped."""
        return "".join(self.parts).strip()

    def find_all(self, tag: str) -> list[Element]:
        """The children with this tag, in order."""
        return [c for c in self.children if c.tag == tag]

    def find(self, tag: str) -> Element | None:
        """The first child with this tag, or ``None``."""
        for c in self.children:
            if c.tag == tag:
                return c
        return None

    def describe(self) -> str:
        """``<Tag>`` as messages name it."""
        return f"<{self.tag}>"


class _Builder:
    def __init__(self, path: str | None) -> None:
        self.path = path
        self.stack: list[Element] = []
        self.root: Element | None = None
        self.count = 0
        self.parser = expat.ParserCreate()
        p = self.parser
        p.buffer_text = True
        p.StartElementHandler = self.start
        p.EndElementHandler = self.end
        p.CharacterDataHandler = self.data
        p.StartDoctypeDeclHandler = self.doctype
        p.EntityDeclHandler = self.entity
        p.ExternalEntityRefHandler = self.external
        p.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)

    def error(self, message: str, line: int | None = None) -> ParseError:
        at = self.parser.CurrentLineNumber if line is None else line
        return ParseError(message, line=at, path=self.path)

    def start(self, tag: str, attrib: dict[str, str]) -> None:
        self.count += 1
        if self.count > MAX_ELEMENTS:
            raise self.error(f"<{tag}>: more than {MAX_ELEMENTS:,} XML elements (see Limits in "
                             "docs/pomdp-files.md)")
        el = Element(tag, dict(attrib), self.parser.CurrentLineNumber)
        if self.stack:
            self.stack[-1].children.append(el)
        else:
            self.root = el
        self.stack.append(el)

    def end(self, tag: str) -> None:
        self.stack.pop()

    def data(self, text: str) -> None:
        if self.stack:
            self.stack[-1].parts.append(text)

    def doctype(self, *args: object) -> None:
        raise self.error("a document type declaration (<!DOCTYPE ...>) is not allowed in a .pomdpx file "
                         "(it could declare entities)")

    def entity(self, *args: object) -> None:
        raise self.error("an entity declaration is not allowed in a .pomdpx file")

    def external(self, *args: object) -> int:
        raise self.error("an external entity is not allowed in a .pomdpx file")


def parse_xml(data: bytes, *, path: str | None = None) -> Element:
    """The root :class:`Element` of the XML document ``data``.

    Raises
    ------
    ParseError
        With the line, for malformed XML (expat's reason in our words), a
        truncated document (naming the element left open and its line), a
        DTD or an entity, or more than :data:`MAX_ELEMENTS` elements.
    """
    b = _Builder(path)
    try:
        b.parser.Parse(data, True)
    except expat.ExpatError as exc:
        if exc.code == expat.errors.codes[expat.errors.XML_ERROR_NO_ELEMENTS] and not b.stack:
            raise ParseError("no XML element: the file is empty or not XML", line=exc.lineno,
                             path=path) from None
        if exc.code in (expat.errors.codes[expat.errors.XML_ERROR_NO_ELEMENTS],
                        expat.errors.codes[expat.errors.XML_ERROR_UNCLOSED_TOKEN],
                        expat.errors.codes[expat.errors.XML_ERROR_UNCLOSED_CDATA_SECTION],
                        expat.errors.codes[expat.errors.XML_ERROR_PARTIAL_CHAR]) and b.stack:
            open_el = b.stack[-1]
            raise ParseError(
                f"truncated XML: the file ends inside <{open_el.tag}> (opened on line {open_el.line})",
                line=exc.lineno, path=path) from None
        reason = expat.errors.messages[exc.code]
        where = f" inside <{b.stack[-1].tag}>" if b.stack else ""
        raise ParseError(f"malformed XML{where}: {reason}", line=exc.lineno, path=path) from None
    except RecursionError:  # pragma: no cover - expat does not recurse; defensive
        raise ParseError("XML nested too deeply", path=path) from None
    assert b.root is not None
    return b.root
