# No tuned mass damper.
name: none
devices: []
