# Generated DDS types (fastddsgen at build time) — target tn::msgs. Filled in by the transport work.
