%YAML:1.0
---
vocabulary:
   k: 2
   L: 1
   scoringType: 0
   weightingType: 0
   nodes: []
   words: []
