#!/usr/bin/env python3
"""Generates bdrl/lcm_layouts.hpp: one wire-layout walker per LCM type, from the .lcm files.

The walkers run before lcm-gen's decoders (lcmtypes/lcm_validate.h): the generated decoders
trust every string length and array count in the bytes, so a hostile message crashes or
exhausts the receiver. A walker checks each length and count against the bytes left and each
variable dimension against its documented maximum, without allocating.

Every variable dimension `x` needs a constant `MAX_X` (upper case) in the same struct, e.g.
`const int32_t MAX_NUM_ENVS = 256;` for `float state[num_envs][state_dim]`. Constants are not
part of LCM's type hash, so adding one keeps the fingerprint. A struct's `MAX_ENCODED_BYTES`
constant, if any, replaces kMaxLcmMessageBytes as its message size cap.

Grammar subset: `package p;`, `struct name { ... }`, members `type name[dim]...;` with
primitive, string or struct types and integer-literal or member dimensions, and
`const type NAME = value, ...;`. Anything else is an error, so the walker never silently
disagrees with lcm-gen.

Usage: gen_lcm_layouts.py OUTPUT.hpp FILE.lcm...
"""

import os
import re
import sys

PRIMITIVE_SIZES = {
    "int8_t": 1,
    "int16_t": 2,
    "int32_t": 4,
    "int64_t": 8,
    "float": 4,
    "double": 8,
    "boolean": 1,
    "byte": 1,
}
INTEGER_TYPES = {"int8_t", "int16_t", "int32_t", "int64_t"}
STRING_MIN_BYTES = 5  # int32 length and the NUL


class LcmError(Exception):
    pass


class Member:
    def __init__(self, type_name, name, dims, line):
        self.type_name = type_name  # primitive, "string" or a struct's short name
        self.name = name
        self.dims = dims  # list of int (fixed) or str (member name)
        self.line = line


class Struct:
    def __init__(self, package, name, path):
        self.package = package
        self.name = name
        self.path = path
        self.members = []
        self.consts = {}  # name -> (type, int value or None)


TOKEN_RE = re.compile(r"\s*(?:([A-Za-z_][A-Za-z0-9_.]*)|(-?0[xX][0-9a-fA-F]+|-?[0-9][0-9.eE+-]*)|(.))")


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def tokenize(text, path):
    tokens = []
    for line_no, line in enumerate(strip_comments(text).split("\n"), start=1):
        pos = 0
        while pos < len(line):
            if line[pos:].strip() == "":
                break
            m = TOKEN_RE.match(line, pos)
            if not m or m.end() == pos:
                raise LcmError(f"{path}:{line_no}: cannot read '{line[pos:]}'")
            ident, number, punct = m.groups()
            if ident is not None:
                tokens.append(("id", ident, line_no))
            elif number is not None:
                tokens.append(("num", number, line_no))
            else:
                if punct not in "{}[];,=":
                    raise LcmError(f"{path}:{line_no}: unexpected '{punct}'")
                tokens.append(("p", punct, line_no))
            pos = m.end()
    return tokens


class Parser:
    def __init__(self, path):
        self.path = path
        with open(path, encoding="utf-8") as f:
            self.tokens = tokenize(f.read(), path)
        self.i = 0

    def error(self, message):
        line = self.tokens[min(self.i, len(self.tokens) - 1)][2] if self.tokens else 0
        raise LcmError(f"{self.path}:{line}: {message}")

    def peek(self):
        return self.tokens[self.i] if self.i < len(self.tokens) else (None, None, 0)

    def take(self, kind=None, value=None):
        tok = self.peek()
        if tok[0] is None or (kind and tok[0] != kind) or (value and tok[1] != value):
            self.error(f"expected {value or kind}, found '{tok[1]}'")
        self.i += 1
        return tok

    def parse(self):
        package = ""
        structs = []
        while self.peek()[0] is not None:
            word = self.take("id")[1]
            if word == "package":
                package = self.take("id")[1]
                self.take("p", ";")
            elif word == "struct":
                structs.append(self.parse_struct(package))
            else:
                self.error(f"unsupported top-level '{word}' (only package and struct)")
        return structs

    def parse_struct(self, package):
        struct = Struct(package, self.take("id")[1], self.path)
        self.take("p", "{")
        while self.peek()[1] != "}":
            if self.peek()[1] == "const":
                self.parse_const(struct)
            else:
                self.parse_member(struct)
        self.take("p", "}")
        return struct

    def parse_const(self, struct):
        self.take("id", "const")
        type_name = self.take("id")[1]
        if type_name not in PRIMITIVE_SIZES or type_name in ("boolean", "byte"):
            self.error(f"unsupported const type '{type_name}'")
        while True:
            name = self.take("id")[1]
            self.take("p", "=")
            value = self.take("num")[1]
            parsed = int(value, 0) if type_name in INTEGER_TYPES else None
            if name in struct.consts:
                self.error(f"duplicate constant {name}")
            struct.consts[name] = (type_name, parsed)
            if self.peek()[1] == ",":
                self.take("p", ",")
                continue
            self.take("p", ";")
            return

    def parse_member(self, struct):
        type_tok = self.take("id")
        type_name = type_tok[1]
        if "." in type_name:
            pkg, _, short = type_name.rpartition(".")
            if pkg != struct.package:
                self.error(f"type '{type_name}' from another package is not supported")
            type_name = short
        name = self.take("id")[1]
        dims = []
        while self.peek()[1] == "[":
            self.take("p", "[")
            kind, value, _ = self.take()
            if kind == "num":
                if not re.fullmatch(r"[0-9]+", value):
                    self.error(f"bad dimension '{value}'")
                dims.append(int(value))
            elif kind == "id":
                dims.append(value)
            else:
                self.error(f"bad dimension '{value}'")
            self.take("p", "]")
        if self.peek()[1] == ",":
            self.error("several members in one declaration are not supported")
        self.take("p", ";")
        struct.members.append(Member(type_name, name, dims, type_tok[2]))


def check(structs):
    by_name = {}
    for s in structs:
        if s.name in by_name:
            raise LcmError(f"{s.path}: struct {s.name} defined twice")
        by_name[s.name] = s
    for s in structs:
        seen = {}
        for m in s.members:
            where = f"{s.path}:{m.line}: {s.name}.{m.name}"
            if m.name in seen:
                raise LcmError(f"{where}: duplicate member")
            if m.type_name not in PRIMITIVE_SIZES and m.type_name != "string" \
                    and m.type_name not in by_name:
                raise LcmError(f"{where}: unknown type '{m.type_name}'")
            for d in m.dims:
                if isinstance(d, int):
                    continue
                dim = seen.get(d)
                if dim is None:
                    raise LcmError(f"{where}: dimension '{d}' is not an earlier member")
                if dim.type_name not in INTEGER_TYPES or dim.dims:
                    raise LcmError(f"{where}: dimension '{d}' is not a scalar integer")
                limit = "MAX_" + d.upper()
                const = s.consts.get(limit)
                if const is None:
                    raise LcmError(f"{where}: dimension '{d}' has no maximum: add "
                                   f"'const int32_t {limit} = ...;' to {s.name}")
                if const[1] is None or const[1] < 0:
                    raise LcmError(f"{where}: {limit} must be a non-negative integer")
            seen[m.name] = m
    # A struct nested in itself, directly or not, would recurse without end.
    def visit(name, stack):
        if name in stack:
            raise LcmError(f"recursive struct {' -> '.join(stack + [name])}")
        for m in by_name[name].members:
            if m.type_name in by_name:
                visit(m.type_name, stack + [name])
    for s in structs:
        visit(s.name, [])
    return by_name


def min_size(struct, by_name, memo):
    """Fewest bytes a struct (without fingerprint) can encode to: variable arrays empty."""
    if struct.name in memo:
        return memo[struct.name]
    total = 0
    for m in struct.members:
        if m.type_name in PRIMITIVE_SIZES:
            elem = PRIMITIVE_SIZES[m.type_name]
        elif m.type_name == "string":
            elem = STRING_MIN_BYTES
        else:
            elem = min_size(by_name[m.type_name], by_name, memo)
        count = 1
        for d in m.dims:
            count *= d if isinstance(d, int) else 0
        total += elem * count
    memo[struct.name] = total
    return total


def dims_expr(struct, m):
    return ", ".join(str(d) if isinstance(d, int) else f"n_{d}" for d in m.dims)


def walker(struct, by_name, memo):
    """The body of LcmLayout<T>::Walk: one reader call per member, in encoding order."""
    dim_names = {d for m in struct.members for d in m.dims if isinstance(d, str)}
    lines = []
    run = []  # consecutive fixed-size members, skipped with one bounds check

    def flush():
        if not run:
            return
        names = run[0][0] if len(run) == 1 else f"{run[0][0]}..{run[-1][0]}"
        lines.append(f'if (!in.Skip("{struct.name}.{names}", {sum(b for _, b in run)})) '
                     "return false;")
        run.clear()

    for m in struct.members:
        field = f'"{struct.name}.{m.name}"'
        fixed = m.type_name in PRIMITIVE_SIZES and m.name not in dim_names and \
            all(isinstance(d, int) for d in m.dims)
        if fixed:
            count = 1
            for d in m.dims:
                count *= d
            run.append((m.name, PRIMITIVE_SIZES[m.type_name] * count))
            continue
        flush()
        if m.name in dim_names:
            size = PRIMITIVE_SIZES[m.type_name]
            lines.append(f"int64_t n_{m.name} = 0;")
            lines.append(f"if (!in.Count({field}, {size}, "
                         f"{struct.package}::{struct.name}::MAX_{m.name.upper()}, "
                         f"&n_{m.name})) return false;")
            continue
        if m.type_name in PRIMITIVE_SIZES:
            size = PRIMITIVE_SIZES[m.type_name]
            if not m.dims:
                lines.append(f"if (!in.Skip({field}, {size})) return false;")
            else:
                lines.append("{")
                lines.append(f"  const int64_t dims[] = {{{dims_expr(struct, m)}}};")
                lines.append(f"  if (!in.Array({field}, {size}, dims, {len(m.dims)})) "
                             "return false;")
                lines.append("}")
            continue
        # Strings and nested structs: walked one element at a time.
        if m.type_name == "string":
            step, least = f"in.String({field})", STRING_MIN_BYTES
        else:
            step = f"LcmLayout<{struct.package}::{m.type_name}>::Walk(in)"
            least = max(1, min_size(by_name[m.type_name], by_name, memo))
        if not m.dims:
            lines.append(f"if (!{step}) return false;")
            continue
        lines.append("{")
        lines.append(f"  const int64_t dims[] = {{{dims_expr(struct, m)}}};")
        lines.append("  int64_t count = 0;")
        lines.append(f"  if (!in.Elements({field}, {least}, dims, {len(m.dims)}, &count)) "
                     "return false;")
        lines.append("  for (int64_t i = 0; i < count; ++i) {")
        lines.append(f"    if (!{step}) return false;")
        lines.append("  }")
        lines.append("}")
    flush()
    if not lines:
        lines.append("(void)in;")
    lines.append("return true;")
    return lines


def generate(structs, sources):
    by_name = check(structs)
    memo = {}
    ordered = []
    # Nested types first: a specialisation must be declared before another's Walk calls it.
    def place(s):
        if s in ordered:
            return
        for m in s.members:
            if m.type_name in by_name:
                place(by_name[m.type_name])
        ordered.append(s)
    for s in sorted(structs, key=lambda s: s.name):
        place(s)
    packages = {s.package for s in structs}
    if len(packages) != 1:
        raise LcmError(f"all types must share one package, found {sorted(packages)}")
    package = packages.pop()

    out = []
    out.append(f"// Generated by lcmtypes/gen_lcm_layouts.py from {len(sources)} .lcm files. "
               "Do not edit.")
    out.append("// Included by lcmtypes/lcm_validate.h, which defines lcm_wire::Reader.")
    out.append("#pragma once")
    out.append("")
    out.append("#ifndef BDRL_LCM_WIRE_READER")
    out.append('#error "include lcmtypes/lcm_validate.h, not this file"')
    out.append("#endif")
    out.append("")
    out.append("#include <cstddef>")
    out.append("#include <cstdint>")
    out.append("")
    for s in sorted(structs, key=lambda s: s.name):
        out.append(f'#include "{package}/{s.name}.hpp"')
    out.append("")
    out.append("namespace bdrl {")
    out.append("")
    for s in ordered:
        out.append(f"// {s.name}: at least {min_size(s, by_name, memo)} bytes after the "
                   "fingerprint.")
        out.append("template <>")
        out.append(f"struct LcmLayout<{package}::{s.name}> {{")
        out.append(f"  static constexpr size_t kMinBytes = {min_size(s, by_name, memo)};")
        cap = s.consts.get("MAX_ENCODED_BYTES")
        if cap is not None and cap[1] is not None:
            out.append(f"  static constexpr size_t kMaxBytes = {cap[1]};  // MAX_ENCODED_BYTES")
        else:
            out.append("  static constexpr size_t kMaxBytes = kMaxLcmMessageBytes;")
        out.append("  static bool Walk(lcm_wire::Reader& in) {")
        for line in walker(s, by_name, memo):
            out.append("    " + line)
        out.append("  }")
        out.append("};")
        out.append("")
    out.append("// The type name of a bdrl fingerprint, or nullptr for another one.")
    out.append("inline const char* LcmTypeNameOf(uint64_t fingerprint) {")
    for s in sorted(structs, key=lambda s: s.name):
        out.append(f"  if (fingerprint == static_cast<uint64_t>({package}::{s.name}::getHash())) "
                   f'return "{s.name}";')
    out.append("  return nullptr;")
    out.append("}")
    out.append("")
    out.append("// Validates a message of whichever bdrl type its fingerprint names; *known is")
    out.append("// false (and the check fails) when the fingerprint is no bdrl type.")
    out.append("inline LcmCheck ValidateAnyLcm(const void* data, size_t size, bool* known) {")
    out.append("  *known = true;")
    out.append("  const uint64_t fingerprint = lcm_wire::PeekFingerprint(data, size);")
    for s in sorted(structs, key=lambda s: s.name):
        out.append(f"  if (fingerprint == static_cast<uint64_t>({package}::{s.name}::getHash())) "
                   f"return ValidateLcm<{package}::{s.name}>(data, size);")
    out.append("  *known = false;")
    out.append('  return lcm_wire::Reader(data, size).Failure("message", "unknown fingerprint", '
               "static_cast<int64_t>(fingerprint), 0);")
    out.append("}")
    out.append("")
    out.append("}  // namespace bdrl")
    return "\n".join(out) + "\n"


def main(argv):
    if len(argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    output, sources = argv[1], argv[2:]
    try:
        structs = []
        for path in sources:
            structs.extend(Parser(path).parse())
        text = generate(structs, sources)
    except LcmError as e:
        sys.stderr.write(f"gen_lcm_layouts: {e}\n")
        return 1
    os.makedirs(os.path.dirname(os.path.abspath(output)), exist_ok=True)
    with open(output + ".tmp", "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(output + ".tmp", output)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
