# The three continuous spans of deck_three_span.yaml (20 + 25 + 20 m, prestressed concrete,
# ballasted track) in the live graph: one stream per span (its mid-span sensor), each span
# judged with its own limits (3.5 m/s^2, L/600 of that span), the passage passing only when
# every span passes.
# ved_bridge_graph --scenario deck_three_span_live.yaml
description: three continuous spans 20 + 25 + 20 m (deck file), live
deck: deck_three_span.yaml
