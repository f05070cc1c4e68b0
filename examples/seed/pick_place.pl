% pick_place.pl -- a SEED long-term memory written for hrcdsl's importer
% (docs/seed.md): the robot puts a cup and a spoon into a tray, following
% the operator's guidance, as examples/pick_two.hrc does.
%
%   hrcdsl import seed examples/seed/pick_place.pl \
%          --behaviors examples/seed/pick_place.toml -o pick_place.hrc
%   hrcdsl run pick_place.hrc
%
% WM keys are written both ways SEED reads them: hand-written `a.b` and
% Prolog listing's `[a|b]`.

:- op(500, xfy, .).
:- op(600, fx, -).

% SEED's WM starts from alive
schema(alive, [[tidyUp, 1, ["TRUE"]]]).
goal(alive, [[cup|placed], spoon.placed]).   % SEED's alive never ends; this one does

schema(tidyUp, [
    [pickPlace(cup), 1, ["TRUE"]],
    [pickPlace(spoon), 1, ["TRUE"]]
]).
goal(tidyUp, [cup.placed, [spoon|placed]]).

% one object: approach it, grasp it, carry it to the tray, drop it
schema(pickPlace(Obj), [
    [approach(Obj), 1, [-gripper.busy]],
    [grasp(Obj), 1, [-gripper.busy, Obj.near]],
    [carry(Obj), 1, [[Obj|held]]],
    [drop(Obj), 1, [Obj.held, tray.near]]
]).
goal(pickPlace(Obj), [Obj.placed]).

% the leaves, bound to behaviours by the behavior map
schema(approach(_), []).
schema(grasp(_), []).
schema(carry(_), []).
schema(drop(_), []).
