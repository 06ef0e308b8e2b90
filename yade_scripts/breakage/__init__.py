"""The breakage callback inside YADE and its parts (docs/breakage-callback.md).

``callback`` (the PyRunner: events, decision, replacement; the stressing events
themselves are ``breakage_plugin.events``, shared by every engine), ``energy`` (kinetic and elastic energy, contact geometry), ``replace``
(fragments in place of a parent), ``clip`` (fragment overlap removal), ``ledger``
(ledger.csv, events.csv, fines.csv, breakage.json).
"""
