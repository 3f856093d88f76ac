"""The request grammar (lark, Earley). Noun phrases are free word sequences; keywords that
end a noun phrase (prepositions, 'to') are excluded from ``WORD`` so parses stay unambiguous.

Covered: find / look for / search for X; where is X; what is on / in Y; put X on / in /
next to Y; bring (me) X [to Y]; remember this as NAME / teach NAME; set up NAME / do NAME;
explore ROOM; help.
"""

from __future__ import annotations

GRAMMAR = r"""
?start: request

?request: find | where | what | put | bring | teach | do | explore | help

find: FIND np
FIND: "find" | "look for" | "search for" | "locate" | "look around for" | "seek" | "go find" | "hunt for"
    | "go look for" | "try to find" | "can you find" | "go and find"

where: WHERE BE? np
     | WHERE np BE
WHERE: "where"
BE: "is" | "are" | "was" | "were" | "'s" | "s"

what: WHAT BE? LOC np
WHAT: "what" | "what's" | "whats" | "what all"

put: PUT np PREP np
PUT: "put" | "place" | "set" | "move" | "stack" | "drop" | "lay"

bring: BRING ME? np (TO np)?
     | GET ME np (TO np)?
BRING: "bring" | "fetch" | "carry" | "deliver" | "hand" | "give"
GET: "get" | "grab"
ME: "me" | "us"
TO: "to" | "for" | "over to" | "into"

teach: REMEMBER THIS_AS name
     | TEACH name
REMEMBER: "remember" | "memorize" | "memorise" | "save" | "store" | "record"
THIS_AS: "this as" | "this scene as" | "this setup as" | "this as task" | "this task as" | "as"
TEACH: "teach" | "learn" | "teach task" | "learn task" | "teach the task" | "learn the task"

do: DO_TASK name
DO_TASK: "set up" | "setup" | "do" | "perform" | "execute" | "run" | "prepare" | "carry out" | "do task" | "run task"

explore: EXPLORE np
EXPLORE: "explore" | "map" | "scan" | "survey" | "look around"

help: HELP
HELP: "help" | "what can you do" | "how do i use this" | "commands" | "usage" | "?"

PREP: "on" | "onto" | "on top of" | "in" | "into" | "inside" | "inside of" | "next to" | "near"
    | "beside" | "by" | "close to" | "alongside"
LOC: "on" | "in" | "inside" | "on top of" | "inside of" | "near" | "next to"

np: WORD+
name: NAME_WORD+

WORD: /(?!(on|onto|in|into|inside|to|next|near|beside|by|close|alongside|for|over|is|are|s|was|were)\b)[a-z0-9][a-z0-9\-']*/
NAME_WORD: /[a-z0-9][a-z0-9_\-']*/

%import common.WS
%ignore WS
"""
