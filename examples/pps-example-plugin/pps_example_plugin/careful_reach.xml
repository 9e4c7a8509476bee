<root BTCPP_format="4" main_tree_to_execute="CarefulReach">
  <!-- The careful reach: the nearest candidate, corrected by the local Jacobian, no retries
       after an occlusion, and a forward motion that gives up after `budget` waypoints (a monitor
       in parallel with it).  The careful_reach stage builds it (create_careful_reach), and the
       tree stage runs it with no Python: {type: trials, params: {skill: tree, tree: .../careful_reach.xml,
       arguments: {budget: 20}}} -->
  <BehaviorTree ID="CarefulReach">
    <Sequence name="CarefulReach">
      <ObserveScene name="ObserveScene" />
      <SelectTarget name="SelectTarget" />
      <SelectCandidates name="SelectCandidates" />
      <ChooseFinalNode name="ChooseByFeature" mode="feature" />
      <CorrectWithJacobian name="CorrectWithJacobian" />
      <PlanPath name="PlanPath" avoid_target="true" avoid_obstacles="false" />
      <Parallel name="MoveWithinBudget" success_count="1" failure_count="1">
        <ReactiveFallback name="MoveForwardWatchingGuarded">
          <StopArmOnReflex name="MoveForwardWatchingReflexGuard" policy="learned" />
          <MoveForwardWatching name="MoveForwardWatching" resume="false" />
        </ReactiveFallback>
        <WaypointBudget name="WaypointBudget" waypoints="{budget}" />
      </Parallel>
      <ReactiveFallback name="ReturnHomeGuarded">
        <StopArmOnReflex name="ReturnHomeReflexGuard" policy="innate" />
        <ReturnHome name="ReturnHome" watch="true" />
      </ReactiveFallback>
      <ObserveOutcome name="ObserveOutcome" />
      <CheckGrasp name="CheckGrasp" />
      <ClassifyReach name="Classify" />
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="CarefulReach">
      <input_port name="budget" type="int" default="20">waypoints the forward motion may pass before the monitor stops it</input_port>
    </SubTree>
    <Action ID="CheckGrasp" />
    <Action ID="ChooseFinalNode">
      <input_port name="mode" type="std::string" default="random">random: any node of the graph; random_candidate: any candidate; feature: the candidate the learned centre feature ranks first; allowed: random, random_candidate, feature</input_port>
    </Action>
    <Action ID="ClassifyReach" />
    <Action ID="CorrectWithJacobian" />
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
    <Action ID="SelectCandidates" />
    <Action ID="SelectTarget">
      <input_port name="label" type="std::string">the label of the object to reach (left out: the largest object in view); allowed: text (or left out)</input_port>
    </Action>
    <Action ID="StopArmOnReflex">
      <input_port name="policy" type="std::string" default="learned">learned: stop as the agent learned to (none learned: as the body does); innate: as the body's reflex arc does; allowed: learned, innate</input_port>
    </Action>
    <Action ID="Succeed" />
    <Action ID="WaypointBudget">
      <input_port name="waypoints" type="int" default="20">allowed: an integer</input_port>
    </Action>
  </TreeNodesModel>
</root>
