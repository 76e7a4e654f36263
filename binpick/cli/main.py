def main() -> int:
    raise SystemExit("binpick: CLI not built yet")
