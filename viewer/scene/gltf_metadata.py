"""Who made a glTF file and on what terms: `asset` (generator, copyright) and KHR_xmp_json_ld.

KHR_xmp_json_ld keeps XMP metadata as JSON-LD packets in the root's extension; the asset (or any
object) names the packet that describes it. The values come in XMP's shapes: a plain string, a
language alternative (`{"@type": "rdf:Alt", "rdf:_1": {"@value": ...}}`), an ordered or unordered
list (`{"@list": [...]}`, `{"@set": [...]}`) or a JSON list. `viewer info` shows the title, the
creators and the licence of the asset's packet; anything malformed is left out, never refused.
"""

from __future__ import annotations

EXTENSION = "KHR_xmp_json_ld"
FIELDS = (  # what `viewer info` shows, and the XMP properties it is read from, the first found
    ("title", ("dc:title",)),
    ("creator", ("dc:creator",)),
    ("licence", ("xmpRights:UsageTerms", "dc:rights", "cc:license", "xmpRights:WebStatement")),
)


def _texts(value, depth: int = 0) -> list[str]:
    """The strings an XMP value holds, in order (nested no deeper than 16 levels: the rest is not read)."""
    if depth > 16:
        return []
    if isinstance(value, str):
        return [value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return [str(value)]
    if isinstance(value, list):
        return [t for v in value for t in _texts(v, depth + 1)]
    if isinstance(value, dict):
        for key in ("@value", "@id", "@list", "@set"):
            if key in value:
                return _texts(value[key], depth + 1)
        alternatives = sorted((k for k in value if k.startswith("rdf:_")), key=lambda k: k[5:].zfill(6))
        if alternatives:
            return _texts(value[alternatives[0]], depth + 1)  # the first alternative (the default language)
    return []


def asset_metadata(tree: dict) -> dict[str, str]:
    """{title, creator, licence, generator, copyright}: those the file says, as one line each."""
    out = {}
    asset = tree.get("asset") if isinstance(tree.get("asset"), dict) else {}
    root = tree.get("extensions") if isinstance(tree.get("extensions"), dict) else {}
    packets = root.get(EXTENSION, {}).get("packets", []) if isinstance(root.get(EXTENSION), dict) else []
    ref = asset.get("extensions", {}).get(EXTENSION, {}) if isinstance(asset.get("extensions"), dict) else {}
    index = ref.get("packet") if isinstance(ref, dict) else None
    if isinstance(packets, list) and isinstance(index, int) and not isinstance(index, bool) and 0 <= index < len(packets) \
            and isinstance(packets[index], dict):
        packet = packets[index]
        for field, keys in FIELDS:
            for key in keys:
                texts = [t.strip() for t in _texts(packet.get(key)) if t.strip()]
                if texts:
                    out[field] = "; ".join(texts)[:200]
                    break
    for key in ("copyright", "generator"):
        if isinstance(asset.get(key), str) and asset[key].strip():
            out[key] = asset[key].strip()[:200]
    return out
