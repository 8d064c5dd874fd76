"""Views of a grammar: an indented text listing, a JSON mapping and a Graphviz DOT drawing."""

from __future__ import annotations

from .grammar import Grammar
from .grammar.model import Choice


def _choice(c: Choice) -> str:
    return ", ".join(f"{n}={lvu}" for n, lvu in sorted(c.by_name.items(), key=lambda kv: kv[1]))


def grammar_to_text(g: Grammar) -> str:
    lines = [f"grammar {g.name} {g.version} ({g.structure} structure)"]
    if g.description:
        lines.append(f"  {g.description}")
    lines.append(f"  session: {g.toggle_name} ... {g.toggle_name}")
    if g.integrity:
        lines.append(f"  check symbol: (sum w_i*lvu_i + L) mod {g.integrity.modulus}, "
                     f"sent as 1..{g.integrity.modulus} LVU")
    else:
        lines.append("  check symbol: none")
    if g.link:
        k = g.link
        lines.append(f"  link (docs/link.md): header of {k.counter_digits} counter digits "
                     f"(base {k.digit_base}, digit d = d+1 LVU) + a {k.tag_bits}-bit tag in "
                     f"{k.tag_symbols} symbols (forgery 2^-{k.tag_bits} per attempt); answers "
                     f"ACK={k.ack} / NACK={k.nack} LVU + {k.counter_digits} counter digits + a "
                     f"{k.ack_tag_bits}-bit tag in {k.ack_tag_symbols} symbols")
    else:
        lines.append("  link: none (no authenticated sessions)")
    lines.append("CategoryType (LVU):")
    for name, lvu in sorted(g.root.by_name.items(), key=lambda kv: kv[1]):
        cat = g.categories[name]
        kind = "AtomicNode" if cat.atomic else "ActionType"
        lines.append(f"  {lvu}  {name}  -> {kind}: {_choice(cat.children)}")
        if cat.atomic:
            continue
        for child, _ in sorted(cat.children.by_name.items(), key=lambda kv: kv[1]):
            a = g.actions[child]
            lines.append(f"       {child}:")
            if g.explicit:
                lines.append(f"         EA: {_choice(a.ea)}    VA: {_choice(a.va)}")
            else:
                lines.append(f"         entity blocks: {a.ea_counts[0]}")
            lines.append(f"         EntityType: {_choice(a.entities)}")
            if g.explicit and a.aux.by_name:
                lines.append(f"         auxiliary ValueType: {_choice(a.aux)}")
            for ent, slots in a.aux_by_entity.items():
                lines.append(f"         auxiliary after {ent}: "
                             + " ; ".join(_choice(s) for s in slots))
    lines.append("EntityType:")
    for e in g.entities.values():
        detail = "intrinsic (no value block)" if e.intrinsic else f"ValueType: {_choice(e.values)}"
        lines.append(f"  {e.name}: {detail}")
    lines.append("ValueType:")
    for v in g.value_types.values():
        detail = "intrinsic (no literal)" if v.intrinsic or v.codec is None else v.codec.describe()
        lines.append(f"  {v.name}: {detail}")
    for n in g.notes:
        lines.append(f"note: {n}")
    return "\n".join(lines)


def grammar_to_json(g: Grammar) -> dict:
    """The grammar's symbols and their LVU as a JSON-able mapping (what the text shows)."""
    def lvus(c: Choice) -> dict[str, int]:
        return dict(sorted(c.by_name.items(), key=lambda kv: kv[1]))

    cats: dict[str, dict] = {}
    for name in lvus(g.root):
        cat = g.categories[name]
        entry: dict = {"lvu": g.root.by_name[name], "atomic": cat.atomic,
                       "children": lvus(cat.children)}
        if not cat.atomic:
            entry["actions"] = {}
            for child in lvus(cat.children):
                a = g.actions[child]
                act: dict = {"entities": lvus(a.entities),
                             "aux_by_entity": {e: [lvus(s) for s in slots]
                                               for e, slots in a.aux_by_entity.items()}}
                if g.explicit:
                    act.update(ea=lvus(a.ea), va=lvus(a.va), aux=lvus(a.aux))
                else:
                    act["entity_blocks"] = a.ea_counts[0]
                entry["actions"][child] = act
        cats[name] = entry
    return {
        "name": g.name, "version": g.version, "structure": g.structure,
        "description": g.description, "toggle": g.toggle_name,
        "integrity_modulus": g.integrity.modulus if g.integrity else None,
        "categories": cats,
        "entities": {e.name: None if e.intrinsic else lvus(e.values)
                     for e in g.entities.values()},
        "value_types": {v.name: None if v.intrinsic or v.codec is None else v.codec.describe()
                        for v in g.value_types.values()},
        "notes": list(g.notes),
    }


def _q(s: str) -> str:
    return '"' + s.replace('"', '\\"') + '"'


def grammar_to_dot(g: Grammar) -> str:
    """The ATN as a DOT digraph, coloured by syntactic group like the dissertation's fig. 3.8;
    edge labels are LVU counts."""
    colours = {"cat": "lightblue", "atomic": "khaki", "action": "palegreen",
               "entity": "lightpink", "value": "plum", "tc": "white"}
    out = [f"digraph {_q(g.name)} {{", "  rankdir=LR; node [style=filled, fontname=Helvetica];",
           f"  TC [label={_q(g.toggle_name)}, shape=doublecircle, fillcolor={colours['tc']}];",
           "  READY [shape=circle, fillcolor=white];", "  TC -> READY;"]
    for name, lvu in g.root.by_name.items():
        cat = g.categories[name]
        out.append(f"  {_q('c:' + name)} [label={_q(name)}, fillcolor={colours['cat']}];")
        out.append(f"  READY -> {_q('c:' + name)} [label={lvu}];")
        for child, clvu in cat.children.by_name.items():
            kind = "atomic" if cat.atomic else "action"
            node = _q(f"{kind[0]}:{child}")
            out.append(f"  {node} [label={_q(child)}, fillcolor={colours[kind]}];")
            out.append(f"  {_q('c:' + name)} -> {node} [label={clvu}];")
            if cat.atomic:
                out.append(f"  {node} -> READY [style=dashed];")
                continue
            a = g.actions[child]
            label = (f"EA {_choice(a.ea)}\\nVA {_choice(a.va)}" if g.explicit else "")
            for ent, elvu in a.entities.by_name.items():
                out.append(f"  {node} -> {_q('e:' + ent)} [label={_q(f'{elvu}')}];")
            aux = dict(a.aux.by_name)
            for slots in a.aux_by_entity.values():
                for slot in slots:
                    aux.update(slot.by_name)
            for vt, vlvu in aux.items():
                out.append(f"  {node} -> {_q('v:' + vt)} [label={_q(f'aux {vlvu}')}, "
                           "style=dashed];")
            if label:
                out.append(f"  {node} [xlabel={_q(label)}];")
    for e in g.entities.values():
        out.append(f"  {_q('e:' + e.name)} [label={_q(e.name)}, fillcolor={colours['entity']}"
                   + (", shape=box" if e.intrinsic else "") + "];")
        for v, vlvu in e.values.by_name.items():
            out.append(f"  {_q('e:' + e.name)} -> {_q('v:' + v)} [label={vlvu}];")
    for v in g.value_types.values():
        shape = ", shape=box" if v.intrinsic else ""
        out.append(f"  {_q('v:' + v.name)} [label={_q(v.name)}, fillcolor={colours['value']}"
                   f"{shape}];")
        if not v.intrinsic:
            out.append(f"  {_q('v:' + v.name)} -> {_q('#' + v.name)};")
            out.append(f"  {_q('#' + v.name)} [label=\"#\", shape=plaintext, style=\"\"];")
    out.append("}")
    return "\n".join(out) + "\n"
