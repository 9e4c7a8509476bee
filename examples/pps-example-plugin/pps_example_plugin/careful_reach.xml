<root BTCPP_format="4" main_tree_to_execute="CarefulReach">
  <!-- create_careful_reach() written out by actions.tree_xml.tree_to_xml: the same skill, run
       with no Python by the tree stage: {type: tree, params: {tree: .../careful_reach.xml}} -->
  <BehaviorTree ID="CarefulReach">
    <Sequence name="CarefulReach" memory="true">
      <ObserveScene name="ObserveScene" />
      <SelectTarget name="SelectTarget" />
      <SelectCandidates name="SelectCandidates" />
      <ChooseFinalNode name="ChooseByFeature" mode="feature" />
      <CorrectWithJacobian name="CorrectWithJacobian" />
      <PlanPath name="PlanPath" avoid_target="true" />
      <Parallel name="MoveWithinBudget" policy="success_on_one">
        <Fallback name="MoveForwardWatchingGuarded" memory="false">
          <StopArmOnReflex name="MoveForwardWatchingReflexGuard" policy="learned" />
          <MoveForwardWatching name="MoveForwardWatching" resume="false" />
        </Fallback>
        <WaypointBudget name="WaypointBudget" waypoints="20" />
      </Parallel>
      <Fallback name="ReturnHomeGuarded" memory="false">
        <StopArmOnReflex name="ReturnHomeReflexGuard" policy="innate" />
        <ReturnHome name="ReturnHome" watch="true" />
      </Fallback>
      <ObserveOutcome name="ObserveOutcome" />
      <Succeed name="NoRetry" />
      <CheckGrasp name="CheckGrasp" />
      <ClassifyReach name="Classify" />
    </Sequence>
  </BehaviorTree>
</root>
