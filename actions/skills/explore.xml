<root BTCPP_format="4" main_tree_to_execute="Explore">
  <!-- observe_bumps: observe the blocks, go to a random node by the shortest path, stop on a
       change, return, compare masks. -->
  <BehaviorTree ID="Explore">
    <Sequence name="Explore">
      <ObserveScene name="ObserveScene" />
      <ChooseFinalNode name="RandomFinalNode" mode="random" />
      <PlanPath name="ShortestPath" />
      <ReactiveFallback name="MoveForwardWatchingGuarded">
        <StopArmOnReflex name="MoveForwardWatchingReflexGuard" policy="learned" />
        <MoveForwardWatching name="MoveForwardWatching" />
      </ReactiveFallback>
      <ReactiveFallback name="ReturnHomeGuarded">
        <StopArmOnReflex name="ReturnHomeReflexGuard" policy="innate" />
        <ReturnHome name="ReturnHome" />
      </ReactiveFallback>
      <ObserveOutcome name="ObserveOutcome" />
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="ChooseFinalNode">
      <input_port name="mode" type="std::string" default="random">random: any node of the graph; random_candidate: any candidate; feature: the candidate the learned centre feature ranks first; allowed: random, random_candidate, feature</input_port>
    </Action>
    <Action ID="MoveForwardWatching">
      <input_port name="resume" type="bool" default="false">first repeat the motion up to where the last pass stopped, ignoring changes; allowed: true, false</input_port>
    </Action>
    <Action ID="ObserveOutcome" />
    <Action ID="ObserveScene" />
    <Action ID="PlanPath">
      <input_port name="avoid_target" type="bool" default="false">leave out the non-final edges whose swept hand meets the target; allowed: true, false</input_port>
      <input_port name="avoid_obstacles" type="bool" default="false">leave out the edges whose swept hand meets another object seen at home (beyond the paper); allowed: true, false</input_port>
    </Action>
    <Action ID="ReturnHome">
      <input_port name="watch" type="bool" default="false">keep the percept P'' at every node of the return (for the grasp check); allowed: true, false</input_port>
    </Action>
    <Action ID="StopArmOnReflex">
      <input_port name="policy" type="std::string" default="learned">learned: stop as the agent learned to (none learned: as the body does); innate: as the body's reflex arc does; allowed: learned, innate</input_port>
    </Action>
  </TreeNodesModel>
</root>
