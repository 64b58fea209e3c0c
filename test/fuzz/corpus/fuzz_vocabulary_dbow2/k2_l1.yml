%YAML:1.0
---
vocabulary:
   k: 2
   L: 1
   scoringType: 0
   weightingType: 0
   nodes:
      - { nodeId:1, parentId:0, weight:3.1573427086627315e+00,
          descriptor:"186 193 143 56 212 210 184 240 207 220 45 237 135 99 140 149 133 166 136 106 99 111 64 220 167 186 170 52 144 18 234 64 " }
      - { nodeId:2, parentId:0, weight:7.8838297454055368e+00,
          descriptor:"217 192 198 189 244 146 190 213 77 209 151 253 47 254 12 7 37 94 197 202 105 26 74 242 138 86 168 90 24 146 95 49 " }
   words:
      - { wordId:0, nodeId:1 }
      - { wordId:1, nodeId:2 }
